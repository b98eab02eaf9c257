r"""Parameter vector of a Planning Movement Primitive and its bounds (eq. (8.4), Tables 8.4, 8.7).

A PMP with ``N`` phases on a system with ``n_q`` positions (state ``x = [q, qd]``,
``n_x = 2 n_q``) and ``n_u`` controls is parametrized by eq. (8.4) without the given final
via-point (``g^{[N]}`` = the target, ``d^{[N]}`` = the rest of the horizon, ch. 8.2.2):

.. math:: \theta = [d^{[1]}, g^{[1]}, r^{[1]}, h^{[1]}, \dots, d^{[N-1]}, g^{[N-1]},
          r^{[N-1]}, h^{[N-1]}, r^{[N]}, h^{[N]}],

``(N - 1)(1 + n_q + n_x + n_u) + n_x + n_u`` entries (8 for the via-point task with ``N = 2``,
``n_q = n_u = 1``; 29 for the 4-link balancer with ``N = 2``). ``d`` [s] are durations, ``g``
via-point positions (their velocities are fixed to zero), and ``r``, ``h`` the *logs* of the
importance factors: ``R^{[i]} = diag(exp r^{[i]})``, ``H^{[i]} = diag(exp h^{[i]})`` (eq. (8.3),
natural logarithm; the ``1/dt`` factor at the via-point is applied by
:class:`~ocskills.movement.pmp.viapoint_cost.ViaPointCost`, not here).

Reading of the tables. Tables 8.4 and 8.7 give the bounds of the factors themselves (e.g.
``[1, 1e6]`` for the position precision), not of their logs: a precision of ``1e-6`` cannot be
the bound of a log-space entry that is meant to vary over decades. We therefore search over
``r = log R``, ``h = log H`` inside ``[log lower, log upper]``, so that one exploration rate in
the unit cube (0.1 for the PMPs) moves every factor by a fixed ratio. Table 8.1 of the thesis
reports its values in base-10 logarithms (``log h = -2.3 = log10(5 dt 0.1)``): convert with
``r / ln(10)`` before comparing.

Table 8.7 lists the 8 precisions of the balancer alternating ``[pos, vel, pos, vel, ...]`` per
joint; our state is ``[q_1..q_4, qd_1..qd_4]``, so :data:`BALANCE_PMP_BOUNDS` holds the position
bounds first, then the velocity bounds. The balancer's via-point bounds are the valid joint
ranges of Table 8.6 (the thesis: "for the first via-point the valid joint angle configuration
is shown in Table 8.6").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array


@dataclass(frozen=True)
class PmpBounds:
    """Bounds of the PMP parameters *as factors* (the units of Tables 8.4 and 8.7).

    Attributes
    ----------
    duration : (float, float)
        Range of each free duration ``d^{[i]}`` [s].
    goal_low, goal_high : tuple of float, length n_q
        Range of each via-point position ``g^{[i]}``.
    precision_low, precision_high : tuple of float, length n_x
        Range of the diagonal of ``R^{[i]}`` (``> 0``; order ``[q, qd]``).
    control_cost_low, control_cost_high : tuple of float, length n_u
        Range of the diagonal of ``H^{[i]}`` (``> 0``).
    """

    duration: tuple[float, float]
    goal_low: tuple[float, ...]
    goal_high: tuple[float, ...]
    precision_low: tuple[float, ...]
    precision_high: tuple[float, ...]
    control_cost_low: tuple[float, ...]
    control_cost_high: tuple[float, ...]

    def __post_init__(self) -> None:
        n_q, n_x, n_u = len(self.goal_low), len(self.precision_low), len(self.control_cost_low)
        if (len(self.goal_high) != n_q or len(self.precision_high) != n_x
                or len(self.control_cost_high) != n_u or n_x != 2 * n_q or n_q < 1 or n_u < 1):
            raise ConfigError(
                "PmpBounds needs n_q goal bounds, n_x = 2 n_q precision bounds and n_u control "
                f"cost bounds (low and high alike), got goal {n_q}/{len(self.goal_high)}, "
                f"precision {n_x}/{len(self.precision_high)}, control cost "
                f"{n_u}/{len(self.control_cost_high)}"
            )
        pairs = [("duration", [self.duration[0]], [self.duration[1]]),
                 ("goal", self.goal_low, self.goal_high),
                 ("precision", self.precision_low, self.precision_high),
                 ("control cost", self.control_cost_low, self.control_cost_high)]
        for name, lo, hi in pairs:
            lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
            if not (np.all(np.isfinite(lo_a)) and np.all(np.isfinite(hi_a))
                    and np.all(lo_a < hi_a)):
                raise BoundsError(f"PMP {name} bounds must be finite with lower < upper, "
                                  f"got {list(lo)} and {list(hi)}")
        if self.duration[0] <= 0:
            raise BoundsError(f"PMP durations must be > 0, got lower bound {self.duration[0]}")
        if min(self.precision_low) <= 0 or min(self.control_cost_low) <= 0:
            raise BoundsError("PMP precision and control cost bounds must be > 0 (they are "
                              "importance factors searched in log space)")

    @property
    def n_q(self) -> int:
        """Number of positions."""
        return len(self.goal_low)

    @property
    def n_x(self) -> int:
        """State dimension ``2 n_q``."""
        return len(self.precision_low)

    @property
    def n_u(self) -> int:
        """Number of controls."""
        return len(self.control_cost_low)


#: Table 8.4 (via-point task): d^[1] in [0.05, 0.4] s, g^[1] in [-2, 2], r^[i] in
#: [[1, 1e-6], [1e6, 1e4]] (position, velocity), h^[i] in [1e-4, 1e-2].
VIAPOINT_PMP_BOUNDS = PmpBounds(
    duration=(0.05, 0.4), goal_low=(-2.0,), goal_high=(2.0,),
    precision_low=(1.0, 1e-6), precision_high=(1e6, 1e4),
    control_cost_low=(1e-4,), control_cost_high=(1e-2,),
)

#: Table 8.7 (4-link balancing): d^[1] in [0.1, 4.6] s, position precisions in [1e-2, 1e4],
#: velocity precisions in [1e-4, 1e2], h in [1e-9, 1e-3]; via-point positions in the valid joint
#: ranges of Table 8.6, in OUR joint order (ankle, knee, hip, shoulder/arm; the thesis lists arm,
#: hip, knee, ankle): ankle [-0.8, 0.8], knee [-0.05, 2.5], hip [-2.0, 0.1], arm [-0.6, 3.0].
BALANCE_PMP_BOUNDS = PmpBounds(
    duration=(0.1, 4.6),
    goal_low=(-0.8, -0.05, -2.0, -0.6), goal_high=(0.8, 2.5, 0.1, 3.0),
    precision_low=(1e-2,) * 4 + (1e-4,) * 4, precision_high=(1e4,) * 4 + (1e2,) * 4,
    control_cost_low=(1e-9,) * 4, control_cost_high=(1e-3,) * 4,
)


def pmp_theta_size(n_phases: int, n_q: int, n_u: int) -> int:
    """Length of ``theta`` without final goal/duration: ``(N-1)(1+3n_q+n_u) + 2n_q + n_u``."""
    for name, v in (("n_phases", n_phases), ("n_q", n_q), ("n_u", n_u)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise ConfigError(f"{name} must be a positive integer, got {v!r}")
    return (n_phases - 1) * (1 + 3 * n_q + n_u) + 2 * n_q + n_u


def pmp_parameter_names(n_phases: int, n_q: int, n_u: int) -> list[str]:
    """Names of the ``theta`` entries, e.g. ``["d1", "g1[0]", "r1[0]", ..., "h2[0]"]``."""
    pmp_theta_size(n_phases, n_q, n_u)
    names: list[str] = []
    for i in range(1, n_phases + 1):
        if i < n_phases:
            names += [f"d{i}"] + [f"g{i}[{j}]" for j in range(n_q)]
        names += [f"r{i}[{j}]" for j in range(2 * n_q)] + [f"h{i}[{j}]" for j in range(n_u)]
    return names


def pmp_parameter_bounds(bounds: PmpBounds, n_phases: int) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds of ``theta`` in search space (durations, goals, log factors).

    Returns
    -------
    lower, upper : ndarray, shape (pmp_theta_size(n_phases, n_q, n_u),)
        ``[d, g, log R_low, log H_low]`` per free phase and ``[log R_low, log H_low]`` for the
        final phase (and the same with the upper bounds).
    """
    pmp_theta_size(n_phases, bounds.n_q, bounds.n_u)
    lo: list[float] = []
    hi: list[float] = []
    for i in range(n_phases):
        if i < n_phases - 1:
            lo += [bounds.duration[0], *bounds.goal_low]
            hi += [bounds.duration[1], *bounds.goal_high]
        lo += list(np.log(bounds.precision_low)) + list(np.log(bounds.control_cost_low))
        hi += list(np.log(bounds.precision_high)) + list(np.log(bounds.control_cost_high))
    return np.array(lo), np.array(hi)


def check_pmp_theta(
    theta: ArrayLike, lower: FloatArray, upper: FloatArray, names: list[str] | None = None,
    check_bounds: bool = True,
) -> FloatArray:
    """Validate a PMP parameter vector: length, NaN/inf and (optionally) the bounds.

    Raises
    ------
    ShapeError
        ``theta`` is not one-dimensional of the length of ``lower``.
    BoundsError
        A NaN or infinite entry, or (``check_bounds``) an entry outside ``[lower, upper]``;
        the message names the index, the parameter and the valid range.
    """
    arr = check_array("theta", theta, ndim=1, finite=False)
    if arr.shape != lower.shape:
        raise ShapeError(
            "PMP theta (eq. (8.4) without the fixed final goal and duration"
            + (f": {', '.join(names)}" if names else "") + ")", lower.shape, arr.shape)
    bad = np.flatnonzero(~np.isfinite(arr))
    if check_bounds and not bad.size:
        bad = np.flatnonzero((arr < lower) | (arr > upper))
    if bad.size:
        i = int(bad[0])
        label = f"theta[{i}]" + (f" ({names[i]})" if names else "")
        kind = "log importance factor" if names and names[i].startswith(("r", "h")) else "parameter"
        raise BoundsError(
            f"{label} = {arr[i]:g} must be a finite {kind} in [{lower[i]:g}, {upper[i]:g}]"
            + (f"; {bad.size} entries are invalid" if bad.size > 1 else "")
        )
    return arr.copy()


def to_unit_cube(theta: ArrayLike, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """``u = (theta - lower) / (upper - lower)`` (the coordinates of the policy search)."""
    th = check_array("theta", theta, lower.shape)
    return np.asarray((th - lower) / (upper - lower))


def from_unit_cube(u: ArrayLike, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """``theta = lower + u (upper - lower)``, inverse of :func:`to_unit_cube`."""
    ua = check_array("u", u, lower.shape)
    return np.asarray(lower + ua * (upper - lower))


def pmp_theta(
    durations: ArrayLike, goals: ArrayLike, precisions: ArrayLike, control_costs: ArrayLike
) -> FloatArray:
    """``theta`` of eq. (8.4) from factors (inverse of :func:`pmp_factors`).

    Parameters
    ----------
    durations : array_like, shape (N - 1,)
        Free durations [s].
    goals : array_like, shape (N - 1, n_q)
        Free via-point positions.
    precisions : array_like, shape (N, n_x)
        Diagonals of ``R^{[i]}`` (``> 0``), ``n_x = 2 n_q`` even.
    control_costs : array_like, shape (N, n_u)
        Diagonals of ``H^{[i]}`` (``> 0``).

    Raises
    ------
    ShapeError
        An array of the wrong shape (``goals`` must hold ``(N - 1) n_q`` entries).
    ConfigError
        An odd ``n_x`` or a factor ``<= 0``.
    """
    R = check_array("precisions", precisions, ndim=2)
    N, n_x = R.shape
    if n_x % 2:
        raise ConfigError(f"PMP precisions need states x = [q, qd] (even n_x), got n_x = {n_x}")
    H = check_array("control_costs", control_costs, (N, None))
    d = check_array("durations", np.atleast_1d(check_array("durations", durations)), (N - 1,))
    g_in = check_array("goals", goals)  # (N - 1, n_q) or the same entries flat
    if g_in.size != (N - 1) * (n_x // 2):
        raise ShapeError("goals", (N - 1, n_x // 2), g_in.shape)
    g = g_in.reshape(N - 1, n_x // 2)
    if np.any(R <= 0) or np.any(H <= 0):
        raise ConfigError("PMP precisions and control costs must be > 0 (theta holds their logs)")
    parts = []
    for i in range(N):
        if i < N - 1:
            parts += [d[i : i + 1], g[i]]
        parts += [np.log(R[i]), np.log(H[i])]
    return np.concatenate(parts)


def pmp_factors(theta: ArrayLike, n_phases: int, n_q: int, n_u: int) -> dict[str, FloatArray]:
    """Split ``theta`` into factors (``exp`` of the log entries).

    Returns ``durations`` (N-1,), ``goals`` (N-1, n_q), ``precisions`` (N, n_x) and
    ``control_costs`` (N, n_u).
    """
    size = pmp_theta_size(n_phases, n_q, n_u)
    th = check_array("theta", theta, (size,))
    n_x, block = 2 * n_q, 1 + 3 * n_q + n_u
    free = th[: (n_phases - 1) * block].reshape(n_phases - 1, block)
    tail = th[(n_phases - 1) * block :]
    r = np.vstack([free[:, 1 + n_q : 1 + n_q + n_x], tail[None, :n_x]])
    h = np.vstack([free[:, 1 + n_q + n_x :], tail[None, n_x:]])
    return {"durations": free[:, 0].copy(), "goals": free[:, 1 : 1 + n_q].copy(),
            "precisions": np.exp(r), "control_costs": np.exp(h)}
