"""Trajectory costs: the planner interface, quadratic, CasADi, limit and sum costs."""
