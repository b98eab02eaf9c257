r"""Static puddle world of ch. 3.5.1: a velocity-controlled point in a maze of puddles.

Dynamics ``x_dot = v_x, y_dot = v_y`` (the control sets the velocity), exactly discretized as
``p' = p + dt u``. The world is the unit square; the true environment step clips the position to
it (the border is a wall; this clipping is the only difference from the linear model
``dynamics``). Step cost, "negative reward proportional to the required time plus penalties for
entering a puddle" (ch. 3.5.1):

.. math:: c(p, u) = dt\,(c_{time} + w \sum_i \max(0, r_i - d_i(p)))

with ``c_time = 1`` per second and ``w = 400`` (Sutton's per-unit-depth puddle penalty relative
to his unit step cost). The episode ends when the point enters the goal disc. The maze layout is
:data:`~ocskills.tasks.puddles.MAZE_PUDDLES` (start (0.1, 0.1), goal disc at (0.9, 0.9) with
radius 0.06; see that constant for the corridors and the narrow passage).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.base import EpisodicTask, symmetric_bounds
from ocskills.tasks.fields import velocity_control
from ocskills.tasks.options import check_nonnegative, check_positive, check_steps
from ocskills.tasks.puddles import MAZE_PUDDLES, Puddle, puddle_depth


@dataclass(eq=False)
class StaticPuddleWorld(EpisodicTask):
    """Static puddle world (ch. 3.5.1).

    Parameters
    ----------
    dt : float
        Time step [s].
    max_speed : float
        Bound on each velocity component ``|v_i|`` [1/s] (world units per second).
    horizon_steps : int
        Maximum number of steps of an episode.
    start : tuple of float
        Start position.
    goal : tuple of float
        Center of the goal disc.
    goal_radius : float
        Radius of the goal disc.
    time_cost : float
        Cost per second of travel.
    puddle_weight : float
        Cost per second and unit of depth inside a puddle.
    puddles : tuple of Puddle
        The puddles (default: the maze).
    noise_std : float
        Control noise [1/s] (0: deterministic as in ch. 3).
    """

    dt: float = 0.05
    max_speed: float = 1.0
    horizon_steps: int = 200
    start: tuple[float, float] = (0.1, 0.1)
    goal: tuple[float, float] = (0.9, 0.9)
    goal_radius: float = 0.06
    time_cost: float = 1.0
    puddle_weight: float = 400.0
    puddles: tuple[Puddle, ...] = MAZE_PUDDLES
    noise_std: float = 0.0
    name: str = field(default="puddle-static", init=False)
    _dyn: OdeDynamics = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_positive(self, "dt", "max_speed", "goal_radius")
        check_steps("horizon_steps", self.horizon_steps)
        check_nonnegative(self, "noise_std", "time_cost", "puddle_weight")
        for key in ("start", "goal"):
            val = np.asarray(getattr(self, key), dtype=float)
            if val.shape != (2,) or np.any(val < 0) or np.any(val > 1):
                raise ConfigError(f"{key} must be a point of the unit square, got {val}")
        if any(len(p.start) != 2 for p in self.puddles):
            raise ConfigError("puddles of the static world must be 2-D")
        self._dyn = OdeDynamics(velocity_control, 2, 2, self.dt, "euler", name="puddle_static")

    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """``|v_i| <= max_speed``."""
        return symmetric_bounds(self.max_speed, 2)

    @property
    def state_bounds(self) -> tuple[FloatArray, FloatArray]:
        """The unit square."""
        return np.zeros(2), np.ones(2)

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """The start position."""
        return np.array(self.start, dtype=np.float64)

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        """Model step, then the position is clipped to the unit square (walls)."""
        return np.clip(self._dyn.step(x, u), 0.0, 1.0)

    def puddle_cost_rate(self, p: FloatArray) -> FloatArray:
        """``w * summed depth`` of positions ``p`` (..., 2) [cost/s]."""
        return self.puddle_weight * puddle_depth(self.puddles, p)

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``dt (c_time + w depth(p))`` (see the module docstring)."""
        return float(self.dt * (self.time_cost + self.puddle_cost_rate(x)))

    def terminated(self, x: FloatArray) -> bool:
        """In the goal disc."""
        return bool(np.linalg.norm(x - np.asarray(self.goal)) <= self.goal_radius)
