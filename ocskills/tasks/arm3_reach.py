r"""3-link arm reaching with obstacles and a center-of-mass penalty (ch. 3.5.2).

Robot ``arm3`` (links 0.5 m, 3/2/1 kg, base at the origin of the x-z plane, ``q = 0`` points
straight up, positive angles tilt backwards towards -x). Kinematic control as in the thesis: the
state is ``q`` (3,), the control sets the joint velocities, ``q' = q + dt u`` with
``|u_i| <= 1 rad/s``, ``dt = 0.05 s``, 200 steps.

The true environment (:meth:`Arm3Reach.transition`) is nonlinear because of the obstacles: the
motion ``q -> q + dt u`` (clipped to the joint ranges +-2.8 rad) is checked at
``collision_checks`` equally spaced points; the arm advances to the last configuration in which
no link (a segment between consecutive joints) intersects an obstacle, i.e. a collision blocks
the motion. The linear ``dynamics`` is the thesis' approximate model ``f_hat``.

Geometry (our choice after Fig. 3.6, boxes ``(x_min, x_max, z_min, z_max)`` [m]): a wall at
``x`` in [0.5, 0.6] with a narrow slot ``z`` in (0.35, 0.6) between its lower part (0, 0.35) and
its upper part (0.6, 1.2), and the floor ``z < -0.01``. The goal region is the disc of radius
0.08 m around (0.85, 0.45) behind the wall, for the tip of link 3; the start is upright at rest.

Step cost, time plus the CoM penalty (ch. 3.5.2): with the horizontal CoM ``c_x(q)`` (from
:meth:`SymbolicModel.com`), the support polygon (the foot) ``|c_x| <= 0.25`` and the neutral zone
``|c_x| <= 0.15``,

.. math:: c(q) = dt\,\Big(c_{time} + w_{com}
          \Big(\frac{\max(0, |c_x| - 0.15)}{0.25 - 0.15}\Big)^2\Big)

zero inside the neutral zone and growing quadratically to ``w_com`` at the support boundary
(and beyond). The episode ends when the tip reaches the goal region.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.core.types import BoolArray
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.base import EpisodicTask, symmetric_bounds
from ocskills.tasks.fields import velocity_control
from ocskills.tasks.options import check_nonnegative, check_positive, check_steps

Box = tuple[float, float, float, float]

#: Obstacles (x_min, x_max, z_min, z_max) [m]: wall with a slot, and the floor.
OBSTACLES: tuple[Box, ...] = (
    (0.5, 0.6, 0.0, 0.35),
    (0.5, 0.6, 0.6, 1.2),
    (-3.0, 3.0, -1.0, -0.01),
)


def wall_obstacles(top: float) -> tuple[Box, ...]:
    """:data:`OBSTACLES` with the upper wall block ending at height ``top`` [m] (> 0.6).

    With ``top`` = 1.2 (the default geometry) no configuration reaches the goal without a link
    through the slot; a lower top opens a second route over the upper block.

    Raises
    ------
    ConfigError
        If ``top`` does not exceed the slot's upper edge 0.6 m.
    """
    (x0, x1, z0, _), floor = OBSTACLES[1], OBSTACLES[2]
    if not top > z0:
        raise ConfigError(f"wall top {top} must exceed the slot's upper edge {z0} m")
    return (OBSTACLES[0], (x0, x1, z0, float(top)), floor)


def segments_hit_box(p0: FloatArray, p1: FloatArray, box: Box) -> BoolArray:
    """:func:`segment_hits_box` for many segments ``p0[k] -> p1[k]`` (n, 2): bool (n,)."""
    t0, t1 = np.zeros(len(p0)), np.ones(len(p0))
    ok = np.ones(len(p0), dtype=bool)
    d = p1 - p0
    for k, (lo, hi) in enumerate(((box[0], box[1]), (box[2], box[3]))):
        delta, start = d[:, k], p0[:, k]
        flat = np.abs(delta) < 1e-15
        ok &= ~(flat & ((start < lo) | (start > hi)))
        with np.errstate(divide="ignore", invalid="ignore"):
            a, b = (lo - start) / delta, (hi - start) / delta
        t0 = np.maximum(t0, np.where(flat, -np.inf, np.minimum(a, b)))
        t1 = np.minimum(t1, np.where(flat, np.inf, np.maximum(a, b)))
    return np.asarray(ok & (t0 <= t1))


def segment_hits_box(p0: FloatArray, p1: FloatArray, box: Box) -> bool:
    """Whether the segment ``p0 -> p1`` (x, z) intersects the closed box (Liang-Barsky)."""
    x_min, x_max, z_min, z_max = box
    t0, t1 = 0.0, 1.0
    d = p1 - p0
    for delta, lo, hi, start in ((d[0], x_min, x_max, p0[0]), (d[1], z_min, z_max, p0[1])):
        if abs(delta) < 1e-15:
            if start < lo or start > hi:
                return False
            continue
        a, b = (lo - start) / delta, (hi - start) / delta
        a, b = min(a, b), max(a, b)
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return False
    return True


@dataclass(eq=False)
class Arm3Reach(EpisodicTask):
    """3-link arm reaching (ch. 3.5.2); see the module docstring.

    Parameters
    ----------
    dt : float
        Control step [s].
    horizon_steps : int
        Maximum episode length.
    max_joint_speed : float
        ``|u_i|`` bound [rad/s].
    start : tuple of float
        Start configuration [rad].
    goal : tuple of float
        Goal center (x, z) [m] of the tip of link 3.
    goal_radius : float
        [m].
    obstacles : tuple of boxes
        ``(x_min, x_max, z_min, z_max)`` [m].
    support_half_width, neutral_half_width : float
        Half widths [m] of the support polygon and the neutral zone around the base.
    time_cost, com_weight : float
        Cost per second, and of the CoM penalty at the support boundary per second.
    collision_checks : int
        Collision checks along each step.
    noise_std : float
        Control noise [rad/s].
    """

    dt: float = 0.05
    horizon_steps: int = 200
    max_joint_speed: float = 1.0
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal: tuple[float, float] = (0.85, 0.45)
    goal_radius: float = 0.08
    obstacles: tuple[Box, ...] = OBSTACLES
    support_half_width: float = 0.25
    neutral_half_width: float = 0.15
    time_cost: float = 1.0
    com_weight: float = 10.0
    collision_checks: int = 4
    noise_std: float = 0.0
    name: str = field(default="arm3-reach", init=False)
    model: SymbolicModel = field(init=False, repr=False)
    _dyn: OdeDynamics = field(init=False, repr=False)
    _lower: FloatArray = field(init=False, repr=False)
    _upper: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_positive(self, "dt", "max_joint_speed", "goal_radius")
        if not 0 < self.neutral_half_width < self.support_half_width:
            raise ConfigError("need 0 < neutral_half_width < support_half_width")
        check_nonnegative(self, "time_cost", "com_weight", "noise_std")
        check_steps("horizon_steps", self.horizon_steps)
        check_steps("collision_checks", self.collision_checks)
        for box in self.obstacles:
            if len(box) != 4 or box[0] > box[1] or box[2] > box[3]:
                raise ConfigError(f"obstacle {box} must be (x_min, x_max, z_min, z_max)")
        spec = robot_spec("arm3")
        self.model = SymbolicModel.from_spec(spec)
        self._lower, self._upper = (np.asarray(b, dtype=float) for b in spec.joint_limits)
        self._dyn = OdeDynamics(velocity_control, 3, 3, self.dt, "euler", name="arm3_kinematic")
        q0 = np.asarray(self.start, dtype=float)
        if q0.shape != (3,) or self.in_collision(q0):
            raise ConfigError(f"start {self.start} must be a collision-free configuration")

    # -- geometry --------------------------------------------------------------------------
    def joint_points(self, q: FloatArray) -> FloatArray:
        """Base, elbows and tip in the x-z plane, shape (4, 2) [m]."""
        names = ("link1_tip", "link2_tip", "link3_tip")
        pts = [self.model.frame_position("link1", q)] + [
            self.model.frame_position(n, q) for n in names
        ]
        return np.array([[p[0], p[2]] for p in pts])

    def tip(self, q: FloatArray) -> FloatArray:
        """Tip of link 3 (x, z) [m]."""
        return self.joint_points(q)[-1]

    def joint_points_many(self, q: FloatArray) -> FloatArray:
        """:meth:`joint_points` of many configurations ``q`` (n, 3), shape (n, 4, 2) [m].

        Planar chain: link ``k`` points along ``(-sin phi_k, cos phi_k)`` with the absolute
        angle ``phi_k = q_1 + ... + q_k`` (up at ``q = 0``, positive angles towards -x).
        """
        lengths = np.array([link.length for link in robot_spec("arm3").links])
        phi = np.cumsum(np.atleast_2d(q), axis=1)
        step = lengths[None, :, None] * np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
        return np.concatenate([np.zeros((phi.shape[0], 1, 2)), np.cumsum(step, axis=1)], axis=1)

    def in_collision_many(self, q: FloatArray) -> BoolArray:
        """:meth:`in_collision` of many configurations ``q`` (n, 3): bool (n,)."""
        pts = self.joint_points_many(q)
        hit = np.zeros(pts.shape[0], dtype=bool)
        for i in range(3):
            for box in self.obstacles:
                hit |= segments_hit_box(pts[:, i], pts[:, i + 1], box)
        return hit

    def com_penalty_many(self, q: FloatArray) -> FloatArray:
        """:meth:`com_penalty` of many configurations ``q`` (n, 3), shape (n,)."""
        links = robot_spec("arm3").links
        pts = self.joint_points_many(q)
        mass = np.array([link.mass for link in links])
        frac = np.array([link.com / link.length for link in links])
        com_x = pts[:, :-1, 0] + frac * (pts[:, 1:, 0] - pts[:, :-1, 0])
        cx = np.abs(com_x @ mass / mass.sum())
        band = self.support_half_width - self.neutral_half_width
        return np.asarray((np.maximum(0.0, cx - self.neutral_half_width) / band) ** 2)

    def in_collision(self, q: FloatArray) -> bool:
        """Whether a link intersects an obstacle."""
        pts = self.joint_points(q)
        return any(
            segment_hits_box(pts[i], pts[i + 1], box)
            for i in range(3) for box in self.obstacles
        )

    def com_penalty(self, q: FloatArray) -> float:
        """``(max(0, |c_x| - neutral) / (support - neutral))^2`` (0 in the neutral zone)."""
        cx = abs(float(self.model.com(q)[0]))
        band = self.support_half_width - self.neutral_half_width
        return (max(0.0, cx - self.neutral_half_width) / band) ** 2

    # -- Task protocol ---------------------------------------------------------------------
    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """``|u_i| <= max_joint_speed``."""
        return symmetric_bounds(self.max_joint_speed, 3)

    @property
    def state_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Joint ranges [rad]."""
        return self._lower.copy(), self._upper.copy()

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """The start configuration."""
        return np.array(self.start, dtype=np.float64)

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        """Move towards ``clip(q + dt u)`` up to the last collision-free check point."""
        target = np.clip(self._dyn.step(x, u), self._lower, self._upper)
        reached = x
        for k in range(1, int(self.collision_checks) + 1):
            q = x + (target - x) * (k / self.collision_checks)
            if self.in_collision(q):
                break
            reached = q
        return np.array(reached, dtype=np.float64)

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``dt (c_time + w_com penalty(q))``."""
        return self.dt * (self.time_cost + self.com_weight * self.com_penalty(x))

    def terminated(self, x: FloatArray) -> bool:
        """Tip in the goal region."""
        return bool(np.linalg.norm(self.tip(x) - np.asarray(self.goal)) <= self.goal_radius)
