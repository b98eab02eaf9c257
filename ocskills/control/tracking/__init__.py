"""Trajectory tracking (ch. 5.2.6): PD, inverse dynamics, torque-constrained inverse dynamics."""
