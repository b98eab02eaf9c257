r"""KKT residuals and exact active-set refinement of a box-constrained QP.

.. math:: \min_u \tfrac12 u^T P u + q^T u \quad\text{s.t.}\quad lb \le u \le ub

with ``P`` symmetric positive definite. KKT conditions (qpsolvers' sign convention for the
bound multipliers ``z``): stationarity ``P u + q + z = 0``, primal feasibility
``lb <= u <= ub``, dual feasibility ``z_i <= 0`` at a lower and ``>= 0`` at an upper bound,
complementarity ``z_i = 0`` off the active set. Used by :mod:`ocskills.control.tracking.id_qp` to
turn
OSQP's iterative solution into one that satisfies these to round-off.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.shapes import FloatArray


def box_kkt(
    P: FloatArray, q: FloatArray, lb: FloatArray, ub: FloatArray, u: FloatArray,
    lower: np.ndarray, upper: np.ndarray,
) -> tuple[FloatArray, float, float, float, float]:
    """Bound multipliers and KKT residuals of ``u`` with the active set ``(lower, upper)``.

    Parameters
    ----------
    P, q : ndarray, shapes (m, m), (m,)
        QP ``min 1/2 u^T P u + q^T u``.
    lb, ub : ndarray, shape (m,)
        Bounds (infinite entries allowed).
    u : ndarray, shape (m,)
        Candidate solution.
    lower, upper : ndarray of bool, shape (m,)
        Controls at their lower / upper bound (a fixed control, ``lb = ub``, in either).

    Returns
    -------
    z : ndarray, shape (m,)
        Multipliers ``-(P u + q)`` on the active set, 0 elsewhere (qpsolvers' convention).
    stationarity, primal, dual, complementarity : float
        ``||P u + q + z||_inf``, largest bound violation, largest multiplier sign violation,
        ``max |z_i| |u_i - bound_i|``.
    """
    g = P @ u + q
    z = np.where(lower | upper, -g, 0.0)
    stationarity = float(np.max(np.abs(g + z), initial=0.0))
    primal = float(np.max(np.concatenate([lb - u, u - ub, [0.0]])))
    sign = ~(lb == ub)  # a fixed control (lb = ub) may have a multiplier of either sign
    dual = float(np.max(np.concatenate([z[lower & sign], -z[upper & sign], [0.0]])))
    gap_lo = np.where(lower, np.abs(u - lb), 0.0)
    gap_hi = np.where(upper, np.abs(ub - u), 0.0)
    comp = float(np.max(np.abs(z) * np.maximum(gap_lo, gap_hi), initial=0.0))
    return z, stationarity, primal, dual, comp


def refine_box_qp(
    P: FloatArray, q: FloatArray, lb: FloatArray, ub: FloatArray, u0: FloatArray,
    z0: FloatArray,
) -> tuple[FloatArray, np.ndarray, np.ndarray] | None:
    """Exact solution of a box QP on the active set suggested by ``(u0, z0)``.

    The active set is read off an approximate solution ``u0`` with multipliers ``z0`` (e.g.
    from OSQP): bounds within ``1e-9 (1 + |bound|)`` or with a multiplier beyond ``1e-10``
    (scaled) are active. On that set the free controls solve
    ``P_FF u_F = -(q_F + P_FA u_A)`` exactly; free controls outside their bounds become
    active and active ones whose multiplier has the wrong sign become free (primal-dual
    active-set steps) until the KKT conditions hold. Fixed controls (``lb = ub``) stay at their
    value.

    Returns
    -------
    (u, lower, upper) or None
        The solution and its active set, or ``None`` if no consistent active set is found
        within ``2 m + 2`` steps (or the reduced system is singular).
    """
    scale_z = 1.0 + float(np.max(np.abs(q), initial=0.0)) + float(np.max(np.abs(P), initial=0.0))
    tol_u = 1e-9 * (1.0 + np.abs(np.where(np.isfinite(lb), lb, 0.0)))
    tol_uu = 1e-9 * (1.0 + np.abs(np.where(np.isfinite(ub), ub, 0.0)))
    tol_z = 1e-10 * scale_z
    fixed = np.isfinite(lb) & (lb == ub)  # always active, multiplier of either sign
    lower = fixed | (np.isfinite(lb) & ((u0 - lb <= tol_u) | (z0 < -tol_z)))
    upper = np.isfinite(ub) & ~lower & ((ub - u0 <= tol_uu) | (z0 > tol_z))
    for _ in range(2 * len(u0) + 2):
        free = ~(lower | upper)
        u = np.where(lower, lb, np.where(upper, ub, 0.0))
        if np.any(free):
            rhs = -(q[free] + P[np.ix_(free, ~free)] @ u[~free])
            try:
                u[free] = np.linalg.solve(P[np.ix_(free, free)], rhs)
            except np.linalg.LinAlgError:
                return None
        z = -(P @ u + q)
        below = free & (u < lb - tol_u)
        above = free & (u > ub + tol_uu)
        wrong_lo = lower & ~fixed & (z > tol_z)
        wrong_hi = upper & (z < -tol_z)
        if not (below.any() or above.any() or wrong_lo.any() or wrong_hi.any()):
            return u, lower, upper
        lower = (lower & ~wrong_lo) | below
        upper = (upper & ~wrong_hi) | above
    return None
