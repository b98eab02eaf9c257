r"""The balancing templates m1, m2 of the ch. 10 appendix as one parametrized movement.

m1 drives each joint to its set-point ``p_1`` with the velocity profile of
:func:`~.velocity_profiles.m1_desired` (``d_1 + d_2`` seconds), then m2 stabilizes it at the
upright value with :func:`~.velocity_profiles.m2_desired` until the episode ends. Each template
tracks its integrated profile with its own PD law

.. math:: u = K_p (q_D(t) - q) + K_d (v_D(t) - \dot q)

(per joint, ``K_p`` [Nm/rad], ``K_d`` [Nm s/rad]). The parameter vector is

.. code-block:: text

    m1: d1, d2, then per joint (p1, c1, c2, kp, kd)     2 + 5 n   (12 for n = 2, 22 for n = 4)
    m2: d1, then per joint (c1, c2, kp, kd)              1 + 4 n   ( 9 for n = 2, 17 for n = 4)

m1 starts from the measured position ``q_0`` after the push, with ``v(0)`` of the appendix the
measured velocity after the push (``m1_start = "measured"``: the plan starts at the robot's
velocity, so the PD torque at step 0 is zero) or the velocity before it, 0 (``"rest"``: the
plan starts at rest and the PD law brakes the push from step 0 on, ``u_0 = -K_d \dot q_0``).
m2 starts at the first control step at or after ``d_1 + d_2``, from the measured state
(``m2_start = "measured"``) or from m1's planned end ``(p_1, 0)`` (``"planned"``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array, check_bounds, check_in_bounds
from ocskills.core.types import FloatArray
from ocskills.movement.templates.velocity_profiles import (
    M1Params,
    M2Params,
    m1_desired,
    m2_desired,
)

__all__ = [
    "M1_STARTS",
    "M2_STARTS",
    "VelocityTemplatePolicy",
    "VelocityTemplates",
    "velocity_template_box",
]

#: Readings of m1's start velocity ``v(0)`` (module docstring).
M1_STARTS = ("measured", "rest")
#: Readings of where m2's profile starts (module docstring).
M2_STARTS = ("measured", "planned")

_M1_JOINT = ("p1", "c1", "c2", "kp", "kd")
_M2_JOINT = ("c1", "c2", "kp", "kd")


def _names(n: int) -> tuple[str, ...]:
    m1 = ["m1.d1", "m1.d2"] + [f"m1.{p}.{j}" for j in range(n) for p in _M1_JOINT]
    m2 = ["m2.d1"] + [f"m2.{p}.{j}" for j in range(n) for p in _M2_JOINT]
    return tuple(m1 + m2)


@dataclass(frozen=True)
class VelocityTemplates:
    """m1 followed by m2 on a chain of ``n`` joints (module docstring).

    Parameters
    ----------
    upright : array_like, shape (n,)
        m2's set-points ``q^*`` [rad] (0, or ``pi`` for ``phi_4`` of the 4-link model).
    lower, upper : array_like, shape (3 + 9 n,)
        The parameter box in the order of :attr:`parameter_names`. Durations, slopes ``c_1``,
        ``c_2`` and m2's decay rate need lower bounds > 0.

    Raises
    ------
    ShapeError
        Bounds of a size other than ``3 + 9 n``.
    ConfigError
        Non-positive lower bounds of durations, slopes or rates, or ``lower > upper``.
    """

    upright: FloatArray
    lower: FloatArray
    upper: FloatArray
    parameter_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        up = check_array("upright", self.upright, (None,))
        n = up.shape[0]
        k = 3 + 9 * n
        lo, hi = check_bounds("velocity-template parameters", self.lower, self.upper)
        if lo.shape != (k,):
            raise ShapeError(f"velocity-template bounds for {n} joints", (k,), lo.shape)
        names = _names(n)
        positive = [i for i, s in enumerate(names) if s.split(".")[1] in ("d1", "d2", "c1", "c2")]
        bad = [names[i] for i in positive if lo[i] <= 0.0]
        if bad:
            raise ConfigError(f"the lower bounds of {', '.join(bad)} must be > 0 (durations, "
                              "slopes and decay rates)")
        object.__setattr__(self, "upright", up)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "parameter_names", names)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.upright.shape[0])

    @property
    def k(self) -> int:
        """Parameter dimension ``3 + 9 n``."""
        return len(self.parameter_names)

    @property
    def k_m1(self) -> int:
        """Parameters of m1, ``2 + 5 n``."""
        return 2 + 5 * self.n_joints

    @property
    def k_m2(self) -> int:
        """Parameters of m2, ``1 + 4 n``."""
        return 1 + 4 * self.n_joints

    def check_parameters(self, w: ArrayLike) -> FloatArray:
        """``w`` (k,) or (B, k) inside the box, as a (B, k) array.

        Raises
        ------
        ShapeError, NonFiniteError, BoundsError
            Wrong size, NaN, or an entry outside the box (the message names it).
        """
        arr = np.asarray(w, dtype=np.float64)
        rows = check_array("velocity-template parameters", arr[None] if arr.ndim == 1 else arr,
                           (None, self.k))
        outside = np.flatnonzero(np.any((rows < self.lower) | (rows > self.upper), axis=1))
        if outside.size:  # raises, naming the first entry outside the box
            check_in_bounds(f"velocity-template parameters (row {int(outside[0])})",
                            rows[outside[0]], self.lower, self.upper)
        return rows

    def split(self, w: ArrayLike) -> tuple[M1Params, M2Params]:
        """m1's and m2's parameters of ``w`` (B, k): per joint (B, n), durations (B, 1)."""
        rows = self.check_parameters(w)
        n, b = self.n_joints, rows.shape[0]
        m1 = rows[:, 2:self.k_m1].reshape(b, n, 5)
        m2 = rows[:, self.k_m1 + 1:].reshape(b, n, 4)
        return (M1Params(m1[:, :, 0], m1[:, :, 1], m1[:, :, 2], m1[:, :, 3], m1[:, :, 4],
                         rows[:, 0:1], rows[:, 1:2]),
                M2Params(m2[:, :, 0], m2[:, :, 1], m2[:, :, 2], m2[:, :, 3],
                         rows[:, self.k_m1:self.k_m1 + 1]))

    def planned(
        self, w: ArrayLike, q0: ArrayLike, v0: ArrayLike, times: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """Desired positions and velocities (B, T, n) at ``times`` (T,) [s], m2 from ``(p_1, 0)``.

        The plan with perfect tracking (Fig. 10.7); ``q0``, ``v0`` (B, n) or (n,) the start.
        """
        m1, m2 = self.split(w)
        t = np.asarray(times, dtype=np.float64)[None, :, None]
        b = m1.p1.shape[0]
        q0a = np.broadcast_to(np.asarray(q0, dtype=np.float64), (b, self.n_joints))[:, None]
        v0a = np.broadcast_to(np.asarray(v0, dtype=np.float64), (b, self.n_joints))[:, None]
        e1 = M1Params(*(a[:, None] for a in m1))
        e2 = M2Params(*(a[:, None] for a in m2))
        q1, v1 = m1_desired(t, q0a, v0a, e1)
        switch = e1.d1 + e1.d2
        q2, v2 = m2_desired(t - switch, e1.p1, np.zeros_like(e1.p1), self.upright, e2)
        first = t < switch
        return np.where(first, q1, q2), np.where(first, v1, v2)


class VelocityTemplatePolicy:
    """The PD tracking policy of m1 then m2 for a batch of parameter vectors (stateful).

    Call :meth:`act_batch` (or :meth:`act` for one vector) at the control steps ``0, 1, 2, ...``
    of one episode in order; step 0 takes the start state. A new episode needs a new policy.
    m1's plan is computed at step 0, m2's when it starts, for the rest of the episode.

    Parameters
    ----------
    templates : VelocityTemplates
        The templates.
    params : array_like, shape (k,) or (B, k)
        Parameter vectors (checked against the box).
    dt : float
        Control step [s].
    n_steps : int
        Episode length in control steps.
    m2_start : {"measured", "planned"}
        Where m2's profile starts (module docstring).
    m1_start : {"measured", "rest"}
        m1's start velocity ``v(0)``: the measured one after the push or 0 (module docstring).
    """

    def __init__(
        self, templates: VelocityTemplates, params: ArrayLike, dt: float, n_steps: int,
        m2_start: str = "measured", *, m1_start: str = "measured",
    ) -> None:
        if m2_start not in M2_STARTS:
            raise ConfigError(f"unknown m2_start {m2_start!r}; valid: {', '.join(M2_STARTS)}")
        if m1_start not in M1_STARTS:
            raise ConfigError(f"unknown m1_start {m1_start!r}; valid: {', '.join(M1_STARTS)}")
        if not (np.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"dt must be a step > 0 [s], got {dt}")
        if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 1:
            raise ConfigError(f"n_steps must be a positive integer, got {n_steps!r}")
        self.templates = templates
        self.m1, self.m2 = templates.split(params)
        self.dt = float(dt)
        self.n_steps = int(n_steps)
        self.m2_start = m2_start
        self.m1_start = m1_start
        n = templates.n_joints
        b = self.m1.p1.shape[0]
        # first control step of m2: the first step at or after d1 + d2
        self.switch_step = np.ceil((self.m1.d1 + self.m1.d2)[:, 0] / self.dt - 1e-9).astype(int)
        self._q_plan = np.zeros((b, self.n_steps, n))
        self._v_plan = np.zeros((b, self.n_steps, n))
        self._next = 0

    @property
    def batch_size(self) -> int:
        """Number of parameter vectors ``B``."""
        return int(self.m1.p1.shape[0])

    def _plan_m1(self, q: FloatArray, v: FloatArray) -> None:
        last = min(int(self.switch_step.max()), self.n_steps)
        t = (np.arange(last) * self.dt)[None, :, None]
        m1 = M1Params(*(a[:, None] for a in self.m1))
        v0 = np.zeros_like(v) if self.m1_start == "rest" else v
        qd, vd = m1_desired(t, q[:, None], v0[:, None], m1)
        self._q_plan[:, :last], self._v_plan[:, :last] = qd, vd

    def _plan_m2(self, rows: np.ndarray, t: int, q: FloatArray, v: FloatArray) -> None:
        tau = (np.arange(self.n_steps - t) * self.dt)[None, :, None]
        m2 = M2Params(*(a[rows][:, None] for a in self.m2))
        if self.m2_start == "planned":
            q, v = self.m1.p1[rows], np.zeros_like(self.m1.p1[rows])
        qd, vd = m2_desired(tau, q[:, None], v[:, None], self.templates.upright, m2)
        self._q_plan[rows, t:], self._v_plan[rows, t:] = qd, vd

    def act_batch(self, x: ArrayLike, t: int) -> FloatArray:
        """Torques (B, n) [Nm] at step ``t`` for states ``x`` (B, 2 n) (unclipped).

        Raises
        ------
        ConfigError
            Steps not called in the order ``0, 1, 2, ...`` or past ``n_steps``.
        ShapeError
            States not of shape (B, 2 n).
        """
        if t != self._next or t >= self.n_steps:
            raise ConfigError(f"VelocityTemplatePolicy is called at step {t} but expects step "
                              f"{self._next} (steps 0, 1, 2, ... < {self.n_steps} of one "
                              "episode)")
        n = self.templates.n_joints
        xs = check_array("states", x, (self.batch_size, 2 * n))
        q, v = xs[:, :n], xs[:, n:]
        if t == 0:
            self._plan_m1(q, v)
        starting = np.flatnonzero(self.switch_step == t)
        if starting.size:
            self._plan_m2(starting, t, q[starting], v[starting])
        self._next += 1
        first = (t < self.switch_step)[:, None]
        kp = np.where(first, self.m1.kp, self.m2.kp)
        kd = np.where(first, self.m1.kd, self.m2.kd)
        return np.asarray(kp * (self._q_plan[:, t] - q) + kd * (self._v_plan[:, t] - v))

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Torque (n,) [Nm] at step ``t`` of a single parameter vector (``B = 1``)."""
        return self.act_batch(np.asarray(x, dtype=np.float64)[None, :], t)[0]


def velocity_template_box(
    set_point_lower: ArrayLike, set_point_upper: ArrayLike, kp_upper: ArrayLike,
    kd_upper: ArrayLike, *, slope: tuple[float, float] = (0.05, 2.0),
    decay: tuple[float, float] = (0.5, 10.0), acceleration: tuple[float, float] = (0.05, 1.0),
    deceleration: tuple[float, float] = (0.05, 1.5),
) -> tuple[FloatArray, FloatArray]:
    """The parameter box (lower, upper), each (3 + 9 n,), of :class:`VelocityTemplates`.

    Parameters
    ----------
    set_point_lower, set_point_upper : array_like, shape (n,)
        Range of m1's set-points ``p_1`` [rad].
    kp_upper, kd_upper : array_like, shape (n,)
        Largest PD gains [Nm/rad], [Nm s/rad] (the lower bound is 0), for both templates.
    slope : (float, float)
        Range of ``c_1``, ``c_2`` (m1) and ``c_1`` (m2).
    decay : (float, float)
        Range of m2's decay rate ``c_2`` [1/s].
    acceleration, deceleration : (float, float)
        Ranges of ``d_1`` (both templates) and m1's ``d_2`` [s].
    """
    p_lo, p_hi = check_bounds("set points", set_point_lower, set_point_upper)
    n = p_lo.shape[0]
    kp = check_array("kp_upper", kp_upper, (n,))
    kd = check_array("kd_upper", kd_upper, (n,))
    lo1 = np.stack([p_lo, np.full(n, slope[0]), np.full(n, slope[0]), np.zeros(n), np.zeros(n)],
                   axis=1).ravel()
    hi1 = np.stack([p_hi, np.full(n, slope[1]), np.full(n, slope[1]), kp, kd], axis=1).ravel()
    lo2 = np.stack([np.full(n, slope[0]), np.full(n, decay[0]), np.zeros(n), np.zeros(n)],
                   axis=1).ravel()
    hi2 = np.stack([np.full(n, slope[1]), np.full(n, decay[1]), kp, kd], axis=1).ravel()
    lower = np.concatenate([[acceleration[0], deceleration[0]], lo1, [acceleration[0]], lo2])
    upper = np.concatenate([[acceleration[1], deceleration[1]], hi1, [acceleration[1]], hi2])
    return lower, upper
