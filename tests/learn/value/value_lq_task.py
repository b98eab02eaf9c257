"""A 1-D linear-quadratic regulator task with a known optimum, for the value-based learners."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.core.types import FloatArray
from ocskills.tasks.base import EpisodicTask, symmetric_bounds


@dataclass(eq=False)
class LqTask(EpisodicTask):
    """``x' = x + dt u``, ``c = dt (x^2 + r u^2)``, ``|u| <= 2``, start 1 (or in [-1, 1])."""

    dt: float = 0.1
    r: float = 0.1
    horizon_steps: int = 30
    random_start: bool = False
    name: str = field(default="lq-1d", init=False)

    def __post_init__(self) -> None:
        self._dyn = LinearDynamics([[1.0]], [[self.dt]], dt=self.dt)

    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """``|u| <= 2``."""
        return symmetric_bounds(2.0, 1)

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """1, or uniform in [-1, 1]."""
        return rng.uniform(-1.0, 1.0, 1) if self.random_start else np.ones(1)

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``dt (x^2 + r u^2)``."""
        return float(self.dt * (x[0] ** 2 + self.r * u[0] ** 2))
