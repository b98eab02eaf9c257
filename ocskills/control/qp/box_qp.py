r"""Box-constrained quadratic programme by projected Newton (the ``boxQP`` of Tassa et al. 2014).

Solves

.. math:: \min_{\delta u} \; \tfrac12 \delta u^T H \delta u + g^T \delta u
          \quad \text{s.t.} \quad lo \le \delta u \le hi

with ``H`` symmetric positive definite. Each iteration splits the dimensions into *clamped*
ones (at a bound with the gradient ``g + H du`` pushing outwards) and *free* ones, takes the
Newton step on the free subspace,

.. math:: \delta u_f \leftarrow -H_{ff}^{-1} (g_f + H_{fc} \delta u_c),

projects it onto the box and backtracks (Armijo) along the projected path. The result
carries the free set and the Cholesky factor of ``H_ff`` which the box-constrained DDP
backward pass needs: there the feedback gains are ``K_f = -H_ff^{-1} Q_{ux,f}`` on the free
dimensions and zero on the clamped ones.

Reference: Y. Tassa, N. Mansard, E. Todorov, "Control-limited differential dynamic
programming", ICRA 2014, doi:10.1109/ICRA.2014.6907001 (Algorithm 1 and the boxQP code).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg.lapack import dpotrf, dpotrs

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import BoolArray, FloatArray


class BoxQPStatus(IntEnum):
    """Termination reason; values ``>= 1`` are successes (as in Tassa's code)."""

    NOT_POSITIVE_DEFINITE = -1
    MAX_ITERATIONS = 1
    STEP_TOO_SMALL = 2
    SMALL_IMPROVEMENT = 4
    SMALL_GRADIENT = 5
    ALL_CLAMPED = 6


class BoxQPResult(NamedTuple):
    """Solution of :func:`box_qp`.

    Attributes
    ----------
    x : ndarray, shape (n,)
        Minimizer ``du``.
    free : ndarray of bool, shape (n,)
        Dimensions not clamped at a bound at the last iteration.
    chol_free : ndarray, shape (n_free, n_free)
        Lower Cholesky factor ``L`` with ``L L^T = H[free][:, free]`` (empty when all clamped).
    status : BoxQPStatus
        Why the iteration stopped; ``status >= 1`` means success.
    iterations : int
        Number of projected-Newton iterations.
    value : float
        Objective ``0.5 x^T H x + g^T x``.
    """

    x: FloatArray
    free: BoolArray
    chol_free: FloatArray
    status: BoxQPStatus
    iterations: int
    value: float

    @property
    def success(self) -> bool:
        """Whether the QP was solved (``status >= 1``)."""
        return int(self.status) >= 1


def _initial_point(lo: FloatArray, hi: FloatArray, x0: FloatArray | None) -> FloatArray:
    if x0 is not None:
        x = np.clip(x0, lo, hi)
    else:
        flo, fhi = np.isfinite(lo), np.isfinite(hi)
        lo0, hi0 = np.where(flo, lo, 0.0), np.where(fhi, hi, 0.0)
        x = np.where(flo & fhi, 0.5 * (lo0 + hi0), np.where(flo, lo0, hi0))
    return np.where(np.isfinite(x), x, 0.0)


def _cholesky(M: FloatArray) -> FloatArray | None:
    """Lower Cholesky factor (LAPACK ``potrf``, zero upper triangle), or None if not PD."""
    L, info = dpotrf(M, lower=1, clean=1)
    return np.asarray(L, dtype=np.float64) if info == 0 else None


def box_qp(
    H: ArrayLike,
    g: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    x0: ArrayLike | None = None,
    *,
    max_iter: int = 100,
    min_grad: float = 1e-10,
    min_rel_improve: float = 1e-14,
    step_dec: float = 0.6,
    min_step: float = 1e-22,
    armijo: float = 0.1,
) -> BoxQPResult:
    """Solve ``min 0.5 x^T H x + g^T x`` subject to ``lower <= x <= upper``.

    Parameters
    ----------
    H : array_like, shape (n, n)
        Symmetric Hessian; must be positive definite on every free subspace that is visited.
    g : array_like, shape (n,)
        Linear term.
    lower, upper : array_like, shape (n,)
        Bounds (``-inf`` / ``inf`` allowed).
    x0 : array_like, shape (n,), optional
        Warm start (projected onto the box); default: box center, or 0 where unbounded.
    max_iter : int
        Iteration budget.
    min_grad : float
        Stop when the free gradient norm ``||(g + H x)_f||`` falls below it.
    min_rel_improve : float
        Stop when the objective improves by less than ``min_rel_improve * |value|``.
    step_dec, min_step, armijo : float
        Backtracking factor, smallest step and Armijo fraction of the projected line search.

    Returns
    -------
    BoxQPResult
        Solution, free set and the Cholesky factor of ``H_ff``. A Hessian that is not
        positive definite on the free set gives ``status = NOT_POSITIVE_DEFINITE`` (no
        exception: DDP reacts by increasing its regularization).

    Raises
    ------
    ShapeError
        Inconsistent shapes.
    BoundsError
        ``lower > upper`` somewhere, or NaN bounds.
    NonFiniteError
        Non-finite ``H``, ``g`` or ``x0``.
    """
    Ha = check_array("H", H, ndim=2)
    n = Ha.shape[0]
    if Ha.shape != (n, n):
        raise ShapeError("H", (n, n), Ha.shape)
    ga = check_array("g", g, (n,))
    lo, hi = check_bounds("box_qp", lower, upper)
    if lo.shape != (n,):
        raise ShapeError("lower", (n,), lo.shape)
    if max_iter < 1:
        raise ConfigError(f"max_iter must be >= 1, got {max_iter}")
    x_init = _initial_point(lo, hi, None if x0 is None else check_array("x0", x0, (n,)))
    return box_qp_core(Ha, ga, lo, hi, x_init, max_iter, min_grad, min_rel_improve, step_dec,
                       min_step, armijo)


def box_qp_core(
    H: FloatArray,
    g: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    x: FloatArray,
    max_iter: int = 100,
    min_grad: float = 1e-10,
    min_rel_improve: float = 1e-14,
    step_dec: float = 0.6,
    min_step: float = 1e-22,
    armijo: float = 0.1,
    chol: FloatArray | None = None,
) -> BoxQPResult:
    """:func:`box_qp` without input validation (the hot path of the DDP backward pass).

    ``x`` must be a finite point inside ``[lo, hi]``; arrays must be float64 and consistent.
    ``chol``, if given, is the lower Cholesky factor of ``H`` (LAPACK ``dpotrf`` with a zeroed
    upper triangle); it is used instead of factorising ``H`` when the first free set is all
    of the dimensions (the factor it would compute). The floating-point operations are those
    of the straightforward numpy transcription of the loop, bit for bit; only its slower
    entry points are replaced: ``np.clip`` / ``np.all`` / ``np.linalg.norm`` / ``@`` by the
    equivalent ufuncs and ``ndarray.dot`` (the same BLAS calls), the clamped set (comparisons
    only) by Python floats, boolean indexing of ``H_ff`` by ``compress``, and the indexing by
    the free set is skipped when nothing is clamped.
    """
    Ha, ga = H, g
    n = ga.shape[0]
    sqrt = math.sqrt
    lo_l, hi_l = lo.tolist(), hi.tolist()

    def clamped_flags(x: FloatArray, grad: FloatArray) -> list[bool]:
        # (x <= lo and grad > 0) or (x >= hi and grad < 0), on Python floats (exact)
        return [(xi <= li and gi > 0) or (xi >= hi_i and gi < 0)
                for xi, gi, li, hi_i in zip(x.tolist(), grad.tolist(), lo_l, hi_l, strict=True)]

    value = float(x.dot(ga) + (0.5 * x).dot(Ha).dot(x))  # objective 0.5 x^T H x + g^T x
    flags = [False] * n
    clamped = np.zeros(n, dtype=bool)
    free = ~clamped
    L: FloatArray = np.zeros((0, 0))
    status = BoxQPStatus.MAX_ITERATIONS
    old_value = value
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - `it` is reported
        if it > 1 and (old_value - value) < min_rel_improve * abs(old_value):
            status = BoxQPStatus.SMALL_IMPROVEMENT
            break
        old_value = value
        grad = ga + Ha.dot(x)
        old_flags, flags = flags, clamped_flags(x, grad)
        clamped = np.array(flags, dtype=bool)
        free = ~clamped
        if all(flags):
            L = np.zeros((0, 0))
            status = BoxQPStatus.ALL_CLAMPED
            break
        some_clamped = any(flags)
        if it == 1 and chol is not None and not some_clamped:
            L = chol
        elif it == 1 or flags != old_flags:
            factor = _cholesky(Ha.compress(free, 0).compress(free, 1) if some_clamped else Ha)
            if factor is None:
                status = BoxQPStatus.NOT_POSITIVE_DEFINITE
                break
            L = factor
        grad_free = grad[free] if some_clamped else grad
        if sqrt(grad_free.dot(grad_free)) < min_grad:  # ||grad_f|| as np.linalg.norm computes it
            status = BoxQPStatus.SMALL_GRADIENT
            break
        search = _newton_direction(Ha, ga, x, clamped, free, L, some_clamped)
        sdotg = float(search.dot(grad))
        if sdotg >= 0:
            # with H_ff positive definite, sdotg = -grad_f^T H_ff^-1 grad_f < 0 unless the free
            # gradient vanishes: a non-negative value is round-off at the optimum
            status = BoxQPStatus.SMALL_GRADIENT
            break
        found = _projected_line_search(Ha, ga, lo, hi, x, search, sdotg, old_value, step_dec,
                                       min_step, armijo)
        if found is None:
            status = BoxQPStatus.STEP_TOO_SMALL
            break
        x, value = found
    if status != BoxQPStatus.NOT_POSITIVE_DEFINITE:
        # make the free set and its factor consistent with the returned point
        final_flags = clamped_flags(x, ga + Ha.dot(x))
        if final_flags != flags:
            free = ~np.array(final_flags, dtype=bool)
            factor = _free_factor(Ha, free)
            if factor is None:
                status = BoxQPStatus.NOT_POSITIVE_DEFINITE
            else:
                L = factor
    return BoxQPResult(x, free, L, status, it, value)  # value = objective at x


def _newton_direction(H: FloatArray, g: FloatArray, x: FloatArray, clamped: BoolArray,
                      free: BoolArray, L: FloatArray, some_clamped: bool) -> FloatArray:
    """``-H_ff^{-1} (g_f + H_fc x_c) - x_f`` on the free dimensions, zero on the clamped ones.

    ``L`` is the lower Cholesky factor of ``H_ff``.
    """
    grad_clamped = g + H.dot(np.where(clamped, x, 0.0))
    if not some_clamped:
        return np.asarray(-dpotrs(L, grad_clamped, lower=1)[0] - x, dtype=np.float64)
    search = np.zeros(x.shape[0])
    search[free] = -dpotrs(L, grad_clamped[free], lower=1)[0] - x[free]
    return search


def _free_factor(H: FloatArray, free: BoolArray) -> FloatArray | None:
    """Cholesky factor of ``H_ff`` (empty if nothing is free), None if not positive definite."""
    if not free.any():
        return np.zeros((0, 0))
    return _cholesky(H.compress(free, 0).compress(free, 1) if not free.all() else H)


def _projected_line_search(
    H: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray, x: FloatArray,
    search: FloatArray, sdotg: float, old_value: float, step_dec: float, min_step: float,
    armijo: float,
) -> tuple[FloatArray, float] | None:
    """Armijo backtracking along the projected path ``clip(x + step search, lo, hi)``.

    Returns the accepted point and its objective, or None once ``step < min_step``.
    """
    minimum, maximum = np.minimum, np.maximum
    step = 1.0
    xc = minimum(maximum(x + step * search, lo), hi)  # projection onto the box
    vc = float(xc.dot(g) + (0.5 * xc).dot(H).dot(xc))
    while (vc - old_value) / (step * sdotg) < armijo:
        step *= step_dec
        xc = minimum(maximum(x + step * search, lo), hi)
        vc = float(xc.dot(g) + (0.5 * xc).dot(H).dot(xc))
        if step < min_step:
            return None
    return xc, vc
