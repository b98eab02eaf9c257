r"""Dynamic puddle world of ch. 4.5.3 (and ch. 3.5.3) in k = 2 or 3 dimensions.

A point mass ``m = 1 kg`` is accelerated by a force ``F`` (|F_i| <= 2 N): ``x = [p, v]``
(2k,), ``p_ddot = F / m``, ``dt = 0.1 s``, 50 steps. The smooth model :attr:`dynamics` is the
double integrator (RK4 with ``F`` held over the step, which is its exact discretization).

The environment step (:meth:`DynamicPuddleWorld.transition`) adds the non-smooth events of the
thesis on top of it: the velocities are clipped to ``[-1, 1]``; if the next position would leave
``[0, 1]^k`` it is clipped to the border, **all** velocities are set to zero and an extra cost of
5 is charged ("whenever the agent was about to leave the predefined area, the velocities were set
to zero and an additional reward of -5 was given"). Planners see only the smooth model.

Step cost, the quadratic reward of ch. 4.5 plus the puddles (Sutton, 1996):

.. math:: c = dt\,\big(c_1 \sum_i w_i (s_i - s_{G,i})^2 + c_2 |F|^2
          + w_p \sum_j \max(0, r_j - d_j(p))\big) \;[+\,5 \text{ at a border event}]

with ``s_G = [1, .., 1, 0, .., 0]`` (goal corner at rest), weights ``w = 1`` on positions and
0.1 on velocities, ``c_1 = 1``, ``c_2 = 0.01``, ``w_p = 400``. The factor ``dt`` makes the cost a
time integral (our choice; the thesis does not state the scale). The episode ends in the goal
area ``sum_i p_i >= k - 0.1`` (Sutton's goal corner). Layouts: 2-D, Sutton's puddles
(:data:`~ocskills.tasks.puddles.SUTTON_PUDDLES`, already on the unit square), start
(0.3, 0.6) inside the pocket the two puddles form; 3-D, :data:`~ocskills.tasks.puddles.PUDDLES_3D`
with start (0.3, 0.6, 0.5). The start is at rest; ``random_start`` draws the position uniformly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.base import EpisodicTask, symmetric_bounds
from ocskills.tasks.fields import point_mass_field
from ocskills.tasks.options import check_nonnegative, check_positive, check_steps
from ocskills.tasks.puddles import PUDDLES_3D, SUTTON_PUDDLES, Puddle, puddle_depth

#: Extra cost of an attempt to leave the area (ch. 4.5.3).
BORDER_COST = 5.0


@dataclass(eq=False)
class DynamicPuddleWorld(EpisodicTask):
    """Dynamic puddle world (ch. 4.5.3) for ``dim`` = 2 or 3.

    Parameters
    ----------
    dim : int
        ``k``, 2 or 3 (fixed by the registered names ``puddle-dynamic-2d/-3d``).
    mass : float
        Point mass [kg] (thesis: 1).
    max_force : float
        ``|F_i|`` bound [N] (thesis: 2).
    max_speed : float
        ``|v_i|`` bound [m/s] (thesis: 1).
    dt : float
        Time step [s] (thesis: 0.1).
    horizon_steps : int
        Episode length (thesis: 50).
    c1, c2 : float
        Weights of the quadratic reward ``r = -c1 |s - s_G|^2 - c2 |a|^2``.
    velocity_weight : float
        Weight of the velocities inside ``|s - s_G|^2`` relative to the positions.
    puddle_weight : float
        Puddle penalty per second and unit depth.
    border_cost : float
        Extra cost of a border event (thesis: 5).
    start : tuple of float, optional
        Start position (default (0.3, 0.6) or (0.3, 0.6, 0.5)).
    random_start : bool
        Draw the start position uniformly from the area outside the goal.
    goal_margin : float
        Goal area ``sum p_i >= dim - goal_margin``.
    noise_std : float
        Control noise [N].
    puddles : tuple of Puddle, optional
        Puddle layout (default per ``dim``, see the module docstring).
    """

    dim: int = 2
    mass: float = 1.0
    max_force: float = 2.0
    max_speed: float = 1.0
    dt: float = 0.1
    horizon_steps: int = 50
    c1: float = 1.0
    c2: float = 0.01
    velocity_weight: float = 0.1
    puddle_weight: float = 400.0
    border_cost: float = BORDER_COST
    start: tuple[float, ...] | None = None
    random_start: bool = False
    goal_margin: float = 0.1
    noise_std: float = 0.0
    puddles: tuple[Puddle, ...] | None = None
    name: str = field(default="", init=False)
    _dyn: OdeDynamics = field(init=False, repr=False)
    layout: tuple[Puddle, ...] = field(init=False)

    def __post_init__(self) -> None:
        if self.dim not in (2, 3):
            raise ConfigError(f"dynamic puddle world dim must be 2 or 3, got {self.dim}")
        self.name = f"puddle-dynamic-{self.dim}d"
        check_positive(self, "mass", "max_force", "max_speed", "dt", "goal_margin")
        check_nonnegative(
            self, "c1", "c2", "velocity_weight", "puddle_weight", "border_cost", "noise_std"
        )
        check_steps("horizon_steps", self.horizon_steps)
        if self.start is None:
            self.start = (0.3, 0.6) if self.dim == 2 else (0.3, 0.6, 0.5)
        start = np.asarray(self.start, dtype=float)
        if start.shape != (self.dim,) or np.any(start < 0) or np.any(start > 1):
            raise ConfigError(f"start must be a point of [0, 1]^{self.dim}, got {self.start}")
        default = SUTTON_PUDDLES if self.dim == 2 else PUDDLES_3D
        self.layout = default if self.puddles is None else tuple(self.puddles)
        if any(len(p.start) != self.dim for p in self.layout):
            raise ConfigError(f"puddles must be {self.dim}-D")
        self._dyn = OdeDynamics(
            point_mass_field(self.dim, self.mass), 2 * self.dim, self.dim, self.dt, "rk4",
            name=f"puddle_dynamic_{self.dim}d",
        )

    # -- Task protocol ---------------------------------------------------------------------
    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """``|F_i| <= max_force``."""
        return symmetric_bounds(self.max_force, self.dim)

    @property
    def state_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Positions in [0, 1], velocities in [-max_speed, max_speed]."""
        k = self.dim
        lo = np.concatenate([np.zeros(k), np.full(k, -self.max_speed)])
        hi = np.concatenate([np.ones(k), np.full(k, self.max_speed)])
        return lo, hi

    @property
    def goal_state(self) -> FloatArray:
        """``s_G``: the goal corner at rest (2 dim,)."""
        return np.concatenate([np.ones(self.dim), np.zeros(self.dim)])

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """Start position at rest (random outside the goal area if ``random_start``)."""
        if not self.random_start:
            return np.concatenate([np.asarray(self.start, dtype=float), np.zeros(self.dim)])
        while True:
            p = rng.uniform(0.0, 1.0, self.dim)
            if not self.in_goal(p):
                return np.concatenate([p, np.zeros(self.dim)])

    def in_goal(self, p: FloatArray) -> bool:
        """Whether the position ``p`` (dim,) is in the goal area."""
        return bool(np.sum(p) >= self.dim - self.goal_margin)

    def leaves_area(self, x: FloatArray, u: FloatArray) -> bool:
        """Whether the model step from ``x`` with ``u`` would leave ``[0, 1]^dim``."""
        p = self._dyn.step(x, u)[: self.dim]
        return bool(np.any(p < 0.0) or np.any(p > 1.0))

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        """Model step plus the velocity limit and the border event (module docstring)."""
        nxt = self._dyn.step(x, u)
        k = self.dim
        p, v = nxt[:k], np.clip(nxt[k:], -self.max_speed, self.max_speed)
        if np.any(p < 0.0) or np.any(p > 1.0):
            return np.concatenate([np.clip(p, 0.0, 1.0), np.zeros(k)])
        return np.concatenate([p, v])

    def event_cost(self, x: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        """``border_cost`` if the step hit the border (ch. 4.5.3), else 0."""
        return self.border_cost if self.leaves_area(x, u) else 0.0

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """Quadratic reward plus puddle penalty, times ``dt`` (no border cost: see transition)."""
        k = self.dim
        err = x - self.goal_state
        w = np.concatenate([np.ones(k), np.full(k, self.velocity_weight)])
        quad = self.c1 * float(np.sum(w * err**2)) + self.c2 * float(np.sum(np.square(u)))
        puddle = self.puddle_weight * float(puddle_depth(self.layout, x[:k]))
        return self.dt * (quad + puddle)

    def terminated(self, x: FloatArray) -> bool:
        """In the goal area."""
        return self.in_goal(x[: self.dim])
