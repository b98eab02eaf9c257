r"""Synchronized bang-bang local controller for double integrators (thesis Sec. 3.5.3).

Each axis ``i`` of ``p_ddot = a``, ``|a_i| <= a_max,i``, moves from ``(p_0, v_0)`` to
``(p_1, v_1)``. Its time-optimal control is bang-bang with one switch: acceleration ``s a_max``
up to the peak velocity ``v_p``, then ``-s a_max``, with

.. math:: v_p^2 = s\, a_{max}\, \Delta p + \tfrac12 (v_0^2 + v_1^2), \qquad
          T^*_i = \frac{v_p - v_0}{s\, a_{max}} + \frac{v_p - v_1}{s\, a_{max}},

``s = +1`` if ``Delta p`` exceeds the distance ``(v_0 + v_1) |v_1 - v_0| / (2 a_max)`` covered by
the direct velocity change, else ``s = -1``; at equality ``s = sign(v_0 + v_1)`` (then
``v_p = v_1`` or ``v_0`` and ``T* = |v_1 - v_0| / a_max``: the other sign gives a valid but
slower profile through a velocity of the opposite direction). "The controller which reaches its
target faster is then slowed down such that all state variables arrive at the target
simultaneously": every axis gets the common duration ``T = max_i T*_i`` (rounded up to whole
control steps) and the two-phase profile ``+A`` on ``[0, t_1)``, ``-A`` on ``[t_1, T]`` of that
duration with the smallest ``|A|``, from the boundary conditions

.. math:: \Delta v = A (2 t_1 - T), \qquad \Delta p - v_0 T = A(-t_1^2 + 2 T t_1 - T^2/2)

(a quadratic in ``t_1``, solved for ``s = 2 t_1 - T`` in the cancellation-free form). Where such
a profile would need ``|A| > a_max`` (the double integrator's inaccessible arrival times) the
duration grows by whole steps until every axis fits. The plan holds each step's mean
acceleration, so the discrete velocities are exact and positions are off by at most
``O(a_max dt^2)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ocskills.control.local.local_plan import LocalPlan, check_plan_options
from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

_TOL = 1e-9


class AxisProfile(NamedTuple):
    """Two-phase acceleration profile of one axis: ``+accel`` until ``switch``, then ``-accel``.

    Attributes
    ----------
    accel : float
        Signed acceleration of the first phase [units / s^2].
    switch : float
        Switching time ``t_1`` [s], in ``[0, duration]``.
    duration : float
        ``T`` [s].
    """

    accel: float
    switch: float
    duration: float


def axis_min_time(p0: float, v0: float, p1: float, v1: float, a_max: float) -> float:
    """Time-optimal duration ``T*`` of one axis (module docstring) [s]."""
    dp, dv = p1 - p0, v1 - v0
    direct = (v0 + v1) * abs(dv) / (2.0 * a_max)  # covered by the direct velocity change
    # at equality the direct change is optimal: vp = v1 or v0 needs s = sign(v0 + v1)
    s = 1.0 if dp > direct or (dp == direct and v0 + v1 > 0) else -1.0
    vp = s * math.sqrt(max(0.0, s * a_max * dp + 0.5 * (v0 * v0 + v1 * v1)))
    return max(0.0, (vp - v0) / (s * a_max)) + max(0.0, (vp - v1) / (s * a_max))


def axis_profile(p0: float, v0: float, p1: float, v1: float, duration: float) -> AxisProfile:
    """Two-phase profile of exactly ``duration`` with the smallest ``|accel|`` (module docstring).

    Raises
    ------
    ConfigError
        For a duration ``<= 0``.
    """
    T = float(duration)
    if not T > 0:
        raise ConfigError(f"profile duration must be positive, got {T}")
    dv = v1 - v0
    e = (p1 - p0) - v0 * T
    scale = max(abs(e) / T**2, abs(dv) / T, 1e-300)
    if abs(dv) <= _TOL * T * scale:  # symmetric profile
        return AxisProfile(4.0 * e / T**2, 0.5 * T, T)
    # the quadratic in s = 2 t_1 - T (then A = dv / s): dv s^2 + (4 e - 2 T dv) s - dv T^2 = 0,
    # discriminant b1^2 + 4 dv^2 T^2 > 0; its roots in the cancellation-free form q / dv and
    # -dv T^2 / q (near the symmetric profile, dv -> 0, the textbook form loses the small root)
    b1 = 4.0 * e - 2.0 * T * dv
    q = -0.5 * (b1 + math.copysign(math.sqrt(b1 * b1 + 4.0 * dv * dv * T * T), b1))
    best: AxisProfile | None = None
    for sw in (q / dv, -dv * T * T / q):
        if not -T * (1 + 2 * _TOL) <= sw <= T * (1 + 2 * _TOL):
            continue
        sw = min(max(sw, -T), T)  # t_1 = (T + s) / 2 in [0, T]
        cand = AxisProfile(dv / sw, 0.5 * (T + sw), T)
        if best is None or abs(cand.accel) < abs(best.accel):
            best = cand
    if best is None:  # cannot happen for real boundary values; keep a bounded answer
        return AxisProfile(math.inf, 0.5 * T, T)
    return best


def profile_state(p0: float, v0: float, prof: AxisProfile, tau: float) -> tuple[float, float]:
    """Position and velocity of the profile at time ``tau`` in ``[0, duration]``."""
    a, t1 = prof.accel, prof.switch
    if tau <= t1:
        return p0 + v0 * tau + 0.5 * a * tau**2, v0 + a * tau
    p1 = p0 + v0 * t1 + 0.5 * a * t1**2
    v_1 = v0 + a * t1
    s = tau - t1
    return p1 + v_1 * s - 0.5 * a * s**2, v_1 - a * s


def step_mean_accelerations(prof: AxisProfile, dt: float, n_steps: int) -> FloatArray:
    """Mean acceleration of the profile over each step ``[k dt, (k+1) dt]`` (n_steps,)."""
    k = np.arange(n_steps, dtype=np.float64)
    lo, hi = k * dt, (k + 1) * dt
    first = np.clip(np.minimum(hi, prof.switch) - lo, 0.0, dt)
    return np.asarray(prof.accel * (2.0 * first - dt) / dt)


class BangBangController:
    """Synchronized per-axis bang-bang controller for ``x = [p, v]`` (module docstring).

    Parameters
    ----------
    max_accel : array_like, shape (k,)
        Acceleration bounds per axis (> 0) [m/s^2].
    dt : float
        Control step [s].
    mass : float
        The control is the force ``mass * a`` [N] (1 for an acceleration input).
    max_speed : float, optional
        Plans whose velocity would exceed this bound anywhere are rejected (``None``: no bound).
    max_steps : int
        Longest plan; ``plan`` returns ``None`` beyond it.
    """

    def __init__(
        self,
        max_accel: FloatArray,
        dt: float,
        mass: float = 1.0,
        max_speed: float | None = None,
        max_steps: int = 200,
    ) -> None:
        acc = check_array("max_accel", max_accel, ndim=1)
        if acc.size == 0 or np.any(acc <= 0):
            raise ConfigError(f"max_accel must be positive per axis, got {acc}")
        if not (math.isfinite(mass) and mass > 0):
            raise ConfigError(f"mass must be positive, got {mass}")
        if max_speed is not None and not max_speed > 0:
            raise ConfigError(f"max_speed must be positive or None, got {max_speed}")
        self.max_accel = acc
        self.dt, self.max_steps = check_plan_options(dt, max_steps)
        self.mass = float(mass)
        self.max_speed = max_speed

    @property
    def n_axes(self) -> int:
        """Number of axes ``k`` (the state has ``2 k`` entries)."""
        return int(self.max_accel.size)

    def min_times(self, start: FloatArray, target: FloatArray) -> FloatArray:
        """Time-optimal duration ``T*_i`` of every axis (k,) [s]."""
        k = self.n_axes
        return np.array([
            axis_min_time(start[i], start[k + i], target[i], target[k + i], self.max_accel[i])
            for i in range(k)
        ])

    def profiles(
        self, start: FloatArray, target: FloatArray, duration: float
    ) -> list[AxisProfile] | None:
        """Every axis' profile of the common ``duration``, or ``None`` if one needs too much."""
        k = self.n_axes
        out = []
        for i in range(k):
            p0, v0, p1, v1 = start[i], start[k + i], target[i], target[k + i]
            prof = axis_profile(p0, v0, p1, v1, duration)
            if abs(prof.accel) > self.max_accel[i] * (1 + 1e-9):
                return None
            if self.max_speed is not None:
                v_peak = abs(profile_state(p0, v0, prof, prof.switch)[1])
                if max(v_peak, abs(v0), abs(v1)) > self.max_speed * (1 + 1e-9):
                    return None
            out.append(prof)
        return out

    def plan(self, start: FloatArray, target: FloatArray) -> LocalPlan | None:
        """The synchronized plan over the fewest whole steps that fit (``None`` if none does).

        Raises
        ------
        ShapeError, NonFiniteError
            If ``start`` or ``target`` is not a finite (2 k,) vector.
        """
        k = self.n_axes
        x0 = check_array("start", start, (2 * k,))
        x1 = check_array("target", target, (2 * k,))
        t_star = float(np.max(self.min_times(x0, x1)))
        n0 = max(1, math.ceil(t_star / self.dt - 1e-9))
        for n in range(n0, self.max_steps + 1):
            profs = self.profiles(x0, x1, n * self.dt)
            if profs is not None:
                acc = np.stack([step_mean_accelerations(p, self.dt, n) for p in profs], axis=1)
                return LocalPlan(x0.copy(), x1.copy(), self.mass * acc, self.dt)
        return None
