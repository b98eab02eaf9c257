r"""Cubic splines through via-points as a movement representation (ch. 5.2.5).

A trajectory is given by ``m`` via-points: time points :math:`t_0 < t_1 < \dots < t_{m-1}` [s]
and control points :math:`\mathbf g_0, \dots, \mathbf g_{m-1}` (one position per DoF). In each
interval :math:`t_i \le t \le t_{i+1}` every DoF is a cubic polynomial

.. math:: y(t) = a_i + b_i (t - t_i) + c_i (t - t_i)^2 + d_i (t - t_i)^3,

with :math:`y(t_i) = g_i`, :math:`y(t_{i+1}) = g_{i+1}` and continuous first and second
derivatives at the interior via-points. The two missing conditions are the boundary conditions:

- ``"clamped"`` (default): given start and end velocities :math:`\dot y(t_0) = v_0`,
  :math:`\dot y(t_{m-1}) = v_{m-1}` (zero by default: the movement starts and ends at rest);
- ``"natural"``: :math:`\ddot y(t_0) = \ddot y(t_{m-1}) = 0`.

The interpolation itself is :class:`scipy.interpolate.CubicSpline`, vectorised over the DoFs.

As a movement primitive (:class:`SplinePrimitive`) the parameters ``w`` are the via-point
positions, where, as the thesis notes, the first via-point (the initial state) and sometimes the
last (the goal) are fixed as prior knowledge; optionally the interval durations
:math:`d_i = t_{i+1} - t_i > 0` are parameters too (a box on durations keeps the times increasing
for every vector inside the bounds, which a box on the times themselves would not).

Outside :math:`[t_0, t_{m-1}]` the desired trajectory rests at the first / last via-point with
zero velocity and acceleration (the movement has not started / is over).

Units: times [s]; positions in the units of the DoF ([rad] or [m]), velocities [unit/s],
accelerations [unit/s^2].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from ocskills.control.tracking.controllers import DesiredTrajectory
from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array, check_bounds, check_in_bounds

Boundary = Literal["clamped", "natural"]
_BOUNDARIES = ("clamped", "natural")


def _check_times(times: ArrayLike) -> FloatArray:
    """Strictly increasing, finite via-point times (m,) with m >= 2."""
    t = check_array("times", times, ndim=1)
    if t.shape[0] < 2:
        raise ShapeError("times", (None,), t.shape)
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0])
        raise ConfigError(
            f"via-point times must be strictly increasing, got times[{i}] = {t[i]:g} >= "
            f"times[{i + 1}] = {t[i + 1]:g}"
        )
    return t


def _broadcast_dof(name: str, value: ArrayLike, n_dof: int, finite: bool = False) -> FloatArray:
    """A scalar or (n_dof,) array as a fresh (n_dof,) array (infinite entries if not finite)."""
    arr = check_array(name, value, finite=finite)
    if arr.ndim == 0:
        return np.full(n_dof, float(arr))
    return check_array(name, arr, (n_dof,), finite=finite).copy()


def fit_cubic_spline(
    times: ArrayLike,
    points: ArrayLike,
    boundary: Boundary = "clamped",
    start_velocity: ArrayLike = 0.0,
    end_velocity: ArrayLike = 0.0,
) -> CubicSpline:
    r"""Cubic spline through via-points, vectorised over the DoFs (ch. 5.2.5).

    Parameters
    ----------
    times : array_like, shape (m,)
        Via-point times :math:`t_0 < \dots < t_{m-1}` [s], strictly increasing, ``m >= 2``.
    points : array_like, shape (m, n_dof)
        Via-point positions :math:`\mathbf g_i` (rows) per DoF (columns).
    boundary : {"clamped", "natural"}
        ``"clamped"``: :math:`\dot y(t_0) = v_0`, :math:`\dot y(t_{m-1}) = v_{m-1}`;
        ``"natural"``: :math:`\ddot y(t_0) = \ddot y(t_{m-1}) = 0` (velocities ignored).
    start_velocity, end_velocity : float or array_like, shape (n_dof,)
        :math:`v_0`, :math:`v_{m-1}` [unit/s] of the clamped spline (default 0: at rest).

    Returns
    -------
    scipy.interpolate.CubicSpline
        ``spline(t, nu)`` gives the ``nu``-th derivative, shape ``t.shape + (n_dof,)``.

    Raises
    ------
    ShapeError, NonFiniteError
        Wrong shapes, or NaN / inf in times, points or velocities.
    ConfigError
        Times not strictly increasing, or an unknown boundary condition.
    """
    t = _check_times(times)
    g = check_array("points", points, (t.shape[0], None))
    if g.shape[1] < 1:
        raise ShapeError("points", (t.shape[0], None), g.shape)
    n_dof = g.shape[1]
    if boundary == "clamped":
        v0 = _broadcast_dof("start_velocity", start_velocity, n_dof, finite=True)
        v1 = _broadcast_dof("end_velocity", end_velocity, n_dof, finite=True)
        bc: str | tuple[tuple[int, FloatArray], tuple[int, FloatArray]] = ((1, v0), (1, v1))
    elif boundary == "natural":
        bc = "natural"
    else:
        raise ConfigError(f"boundary must be one of {_BOUNDARIES}, got {boundary!r}")
    return CubicSpline(t, g, axis=0, bc_type=bc, extrapolate=False)


def evaluate_spline(
    spline: CubicSpline, t: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Position, velocity and acceleration of ``spline`` at times ``t``, resting outside.

    Parameters
    ----------
    spline : scipy.interpolate.CubicSpline
        From :func:`fit_cubic_spline` (knots ``spline.x``, values of shape (m, n_dof)).
    t : array_like, shape (n,)
        Query times [s], any order; before :math:`t_0` the result is
        :math:`(\mathbf g_0, 0, 0)`, after :math:`t_{m-1}` it is :math:`(\mathbf g_{m-1}, 0, 0)`.

    Returns
    -------
    y, yd, ydd : ndarray, shape (n, n_dof)
        :math:`y(t)`, :math:`\dot y(t)`, :math:`\ddot y(t)`.
    """
    tq = check_array("t", t, ndim=1)
    knots = spline.x
    slack = 1e-12 * max(1.0, float(np.max(np.abs(knots))))  # grid times k dt vs. knots [s]
    inside = (tq >= knots[0] - slack) & (tq <= knots[-1] + slack)
    tc = np.clip(tq, knots[0], knots[-1])
    y = np.asarray(spline(tc, 0), dtype=np.float64)
    yd = np.where(inside[:, None], np.asarray(spline(tc, 1)), 0.0)
    ydd = np.where(inside[:, None], np.asarray(spline(tc, 2)), 0.0)
    return y, yd, ydd


@dataclass(frozen=True)
class SplinePrimitive:
    r"""Cubic-spline movement primitive with a bounded parameter vector (ch. 5.2.5).

    Parameters
    ----------
    times : array_like, shape (m,)
        Via-point times [s], strictly increasing.
    points : array_like, shape (m, n_dof)
        Via-point positions.
    boundary : {"clamped", "natural"}
        Boundary condition (see :func:`fit_cubic_spline`).
    start_velocity, end_velocity : float or array_like (n_dof,)
        Clamped boundary velocities [unit/s] (default 0).
    fix_start, fix_end : bool
        Keep the first (initial state, default) / last (goal) via-point out of the parameters.
    learn_durations : bool
        Append the interval durations :math:`d_i = t_{i+1} - t_i` (m - 1,) [s] to the parameters;
        :math:`t_0` stays fixed.
    position_lower, position_upper : float or array_like (n_dof,)
        Bounds of every free via-point position (default unbounded).
    duration_lower, duration_upper : float
        Bounds of every duration [s] (``duration_lower > 0``; default ``[1e-3, inf)``).

    Notes
    -----
    The parameter vector is

    .. math:: \mathbf w = [\mathbf g_{i_0}, \mathbf g_{i_1}, \dots, (d_0, \dots, d_{m-2})]

    with the free via-points (all but the fixed first / last) concatenated row by row
    (``n_free * n_dof`` entries), then the durations if ``learn_durations``.
    """

    times: FloatArray
    points: FloatArray
    boundary: Boundary = "clamped"
    start_velocity: ArrayLike = 0.0
    end_velocity: ArrayLike = 0.0
    fix_start: bool = True
    fix_end: bool = False
    learn_durations: bool = False
    position_lower: ArrayLike = -np.inf
    position_upper: ArrayLike = np.inf
    duration_lower: float = 1e-3
    duration_upper: float = np.inf
    spline: CubicSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        spline = fit_cubic_spline(self.times, self.points, self.boundary,
                                  self.start_velocity, self.end_velocity)
        object.__setattr__(self, "times", np.array(spline.x, dtype=np.float64))
        object.__setattr__(self, "points", check_array("points", self.points, ndim=2).copy())
        object.__setattr__(self, "spline", spline)
        n_dof = self.n_dof
        lo, hi = check_bounds(
            "via-point position",
            _broadcast_dof("position_lower", self.position_lower, n_dof),
            _broadcast_dof("position_upper", self.position_upper, n_dof),
        )
        object.__setattr__(self, "position_lower", lo)
        object.__setattr__(self, "position_upper", hi)
        if not (np.isfinite(self.duration_lower) and self.duration_lower > 0.0):
            raise BoundsError(
                f"duration_lower must be a finite positive duration [s], got {self.duration_lower}"
            )
        check_bounds("duration", self.duration_lower, self.duration_upper)
        if self.fix_start and self.fix_end and self.n_via == 2 and not self.learn_durations:
            raise ConfigError(
                "a spline with 2 via-points, both fixed and fixed times, has no parameters; "
                "add via-points, free an end point or set learn_durations=True"
            )
        lo_w, hi_w = self.bounds
        check_in_bounds("initial spline parameters", self.to_vector(), lo_w, hi_w)

    # -- sizes -------------------------------------------------------------------------------
    @property
    def n_via(self) -> int:
        """Number of via-points ``m``."""
        return int(self.times.shape[0])

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return int(self.points.shape[1])

    @property
    def free_indices(self) -> tuple[int, ...]:
        """Indices of the via-points whose positions are parameters."""
        first = 1 if self.fix_start else 0
        last = self.n_via - 1 if self.fix_end else self.n_via
        return tuple(range(first, last))

    @property
    def n_params(self) -> int:
        """Length of the parameter vector."""
        n_dur = self.n_via - 1 if self.learn_durations else 0
        return len(self.free_indices) * self.n_dof + n_dur

    @property
    def duration(self) -> float:
        """Movement duration :math:`t_{m-1} - t_0` [s]."""
        return float(self.times[-1] - self.times[0])

    # -- parameter vector ----------------------------------------------------------------------
    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """``(lower, upper)`` of the parameter vector, each (n_params,)."""
        n_free = len(self.free_indices)
        lo = [np.tile(self.position_lower, n_free)]
        hi = [np.tile(self.position_upper, n_free)]
        if self.learn_durations:
            lo.append(np.full(self.n_via - 1, float(self.duration_lower)))
            hi.append(np.full(self.n_via - 1, float(self.duration_upper)))
        return np.concatenate(lo), np.concatenate(hi)

    def to_vector(self) -> FloatArray:
        """The parameter vector ``w`` (n_params,) (see the class notes for the layout)."""
        parts = [self.points[list(self.free_indices)].ravel()]
        if self.learn_durations:
            parts.append(np.diff(self.times))
        return np.concatenate(parts)

    def from_vector(self, w: ArrayLike) -> SplinePrimitive:
        """A copy with the parameters ``w`` (n_params,); the fixed via-points are kept.

        Raises
        ------
        ShapeError, NonFiniteError
            Wrong length or non-finite entries.
        BoundsError
            An entry outside :attr:`bounds`.
        """
        lo, hi = self.bounds
        wv = check_in_bounds("spline parameters", check_array("w", w, (self.n_params,)), lo, hi)
        free = list(self.free_indices)
        n_pos = len(free) * self.n_dof
        points = self.points.copy()
        points[free] = wv[:n_pos].reshape(len(free), self.n_dof)
        times = self.times
        if self.learn_durations:
            times = self.times[0] + np.concatenate([[0.0], np.cumsum(wv[n_pos:])])
        return SplinePrimitive(
            times, points, self.boundary, self.start_velocity, self.end_velocity,
            self.fix_start, self.fix_end, self.learn_durations,
            self.position_lower, self.position_upper, self.duration_lower, self.duration_upper,
        )

    # -- trajectory ------------------------------------------------------------------------------
    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y, yd, ydd)`` each (n, n_dof) at times ``t`` (n,) [s]; see :func:`evaluate_spline`."""
        return evaluate_spline(self.spline, t)

    def desired_trajectory(
        self, dt: float, T: int
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Desired trajectory on the grid ``t_k = k dt``, ``k = 0 .. T``.

        Parameters
        ----------
        dt : float
            Time step [s].
        T : int
            Number of steps; the result has ``T + 1`` rows (the layout of
            :class:`ocskills.control.tracking.controllers.DesiredTrajectory`).

        Returns
        -------
        y, yd, ydd : ndarray, shape (T + 1, n_dof)
            Positions, velocities [unit/s] and accelerations [unit/s^2].
        """
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a positive time step [s], got {dt}")
        if isinstance(T, bool) or not isinstance(T, int | np.integer) or T < 0:
            raise ConfigError(f"T must be a non-negative number of steps, got {T!r}")
        return self.evaluate(np.arange(int(T) + 1) * float(dt))

    def tracking_trajectory(self, dt: float, T: int) -> DesiredTrajectory:
        """:meth:`desired_trajectory` as the input of the tracking controllers (ch. 5.2.6).

        E.g. ``PDPolicy(spline.tracking_trajectory(dt, T), k_pos, k_vel)`` or
        ``InverseDynamicsPolicy(model, spline.tracking_trajectory(dt, T), k_pos, k_vel)``.
        """
        return DesiredTrajectory(*self.desired_trajectory(dt, T))
