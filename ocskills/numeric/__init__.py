"""Numeric rigid-body models of the robot descriptions (Pinocchio, placo)."""
