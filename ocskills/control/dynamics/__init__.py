"""Dynamics helpers: linear dynamics, batched linearization, compiled CasADi steps."""
