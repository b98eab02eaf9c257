"""Linear(-affine) test systems for the iLQG and linearization tests (from the package)."""

from __future__ import annotations

from ocskills.control.dynamics.linear_dynamics import LinearDynamics as AffineDynamics
from ocskills.control.dynamics.linear_dynamics import random_lq_problem

__all__ = ["AffineDynamics", "random_lq_problem"]
