r"""The projected-Newton box QP of :mod:`~ocskills.control.qp.box_qp` as a numba kernel.

The same iteration as :func:`~ocskills.control.qp.box_qp.box_qp_core` (Tassa, Mansard &
Todorov 2014, Algorithm 1 and the ``boxQP`` code): clamped set, Newton step on the free
subspace ``-H_ff^{-1} (g_f + H_fc x_c)``, projection onto the box, Armijo backtracking along the
projected path, and the free set and factor made consistent with the returned point. It runs
inside the compiled iLQG backward pass
(:mod:`~ocskills.control.ilqg.recursion_kernel`); the factorisations and solves are those of
:mod:`~ocskills.control.dense_kernels`, so results agree with :func:`box_qp_core` to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from ocskills.control.dense_kernels import cholesky_lower, cholesky_solve
from ocskills.control.qp.box_qp import BoxQPStatus
from ocskills.core.numba_cache import njit
from ocskills.core.types import BoolArray, FloatArray, IntArray

#: :class:`~ocskills.control.qp.box_qp.BoxQPStatus` values as ints (numba takes no enums).
NOT_POSITIVE_DEFINITE = int(BoxQPStatus.NOT_POSITIVE_DEFINITE)
MAX_ITERATIONS = int(BoxQPStatus.MAX_ITERATIONS)
STEP_TOO_SMALL = int(BoxQPStatus.STEP_TOO_SMALL)
SMALL_IMPROVEMENT = int(BoxQPStatus.SMALL_IMPROVEMENT)
SMALL_GRADIENT = int(BoxQPStatus.SMALL_GRADIENT)
ALL_CLAMPED = int(BoxQPStatus.ALL_CLAMPED)


@njit(cache=True, nogil=True)
def objective(H: FloatArray, g: FloatArray, x: FloatArray) -> float:
    """``g^T x + (x / 2)^T H x`` (summed as :func:`box_qp_core` does)."""
    n = g.shape[0]
    lin = 0.0
    for i in range(n):
        lin += x[i] * g[i]
    quad = 0.0
    for j in range(n):
        w = 0.0
        for i in range(n):
            w += (0.5 * x[i]) * H[i, j]
        quad += w * x[j]
    return lin + quad


@njit(cache=True, nogil=True)
def _gradient(H: FloatArray, g: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """``out = g + H x``."""
    n = g.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += H[i, j] * x[j]
        out[i] = g[i] + s


@njit(cache=True, nogil=True)
def clamped_set(x: FloatArray, grad: FloatArray, lo: FloatArray, hi: FloatArray,
                clamped: BoolArray) -> int:
    """Fill ``clamped`` (at a bound, gradient pushing outwards); return the number clamped."""
    count = 0
    for i in range(x.shape[0]):
        c = (x[i] <= lo[i] and grad[i] > 0.0) or (x[i] >= hi[i] and grad[i] < 0.0)
        clamped[i] = c
        count += c
    return count


@njit(cache=True, nogil=True)
def free_index(clamped: BoolArray, idx: IntArray) -> int:
    """Write the indices of the free dimensions into ``idx``; return their number."""
    nf = 0
    for i in range(clamped.shape[0]):
        if not clamped[i]:
            idx[nf] = i
            nf += 1
    return nf


@njit(cache=True, nogil=True)
def _project(x: FloatArray, step: float, search: FloatArray, lo: FloatArray,
             hi: FloatArray, out: FloatArray) -> None:
    """``out = min(max(x + step search, lo), hi)`` with NaN propagating (as numpy's)."""
    for i in range(x.shape[0]):
        v = x[i] + step * search[i]
        if v < lo[i]:
            v = lo[i]
        if v > hi[i]:
            v = hi[i]
        out[i] = v


@njit(cache=True, nogil=True)
def _same(a: BoolArray, b: BoolArray) -> bool:
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@njit(cache=True, nogil=True)
def box_qp_kernel(
    H: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray, x: FloatArray,
    chol: FloatArray, has_chol: bool, max_iter: int, min_grad: float, min_rel_improve: float,
    step_dec: float, min_step: float, armijo: float, free: BoolArray, L: FloatArray,
    idx: IntArray,
) -> tuple[int, int, float, int]:
    """Projected Newton for ``min 0.5 x^T H x + g^T x``, ``lo <= x <= hi`` (module docstring).

    Parameters
    ----------
    H : ndarray, shape (n, n)
        Symmetric Hessian.
    g, lo, hi : ndarray, shape (n,)
        Linear term and bounds.
    x : ndarray, shape (n,)
        Finite start inside the box; overwritten by the minimizer.
    chol : ndarray, shape (n, n)
        Lower Cholesky factor of ``H`` if ``has_chol`` (used while nothing is clamped).
    has_chol : bool
        Whether ``chol`` holds the factor.
    max_iter, min_grad, min_rel_improve, step_dec, min_step, armijo
        As :func:`~ocskills.control.qp.box_qp.box_qp`.
    free : ndarray of bool, shape (n,)
        Output: the free set at the returned point.
    L : ndarray, shape (n, n)
        Output: the lower factor of ``H_ff`` in its leading ``n_free x n_free`` block.
    idx : ndarray of int, shape (n,)
        Output: the free dimensions in its first ``n_free`` entries.

    Returns
    -------
    status, iterations, value, n_free : int, int, float, int
        :class:`~ocskills.control.qp.box_qp.BoxQPStatus` value, projected-Newton iterations,
        objective at ``x`` and the size of the free set.
    """
    n = g.shape[0]
    grad = np.empty(n)
    gc = np.empty(n)
    search = np.empty(n)
    xc = np.empty(n)
    b = np.empty(n)
    clamped = np.zeros(n, dtype=np.bool_)
    old = np.zeros(n, dtype=np.bool_)
    value = objective(H, g, x)
    old_value = value
    nf = n
    status = MAX_ITERATIONS
    it = 0
    for it in range(1, max_iter + 1):
        if it > 1 and (old_value - value) < min_rel_improve * abs(old_value):
            status = SMALL_IMPROVEMENT
            break
        old_value = value
        _gradient(H, g, x, grad)
        old[:] = clamped
        n_clamped = clamped_set(x, grad, lo, hi, clamped)
        if n_clamped == n:
            nf = 0
            status = ALL_CLAMPED
            break
        if it == 1 and has_chol and n_clamped == 0:
            nf = free_index(clamped, idx)
            L[:n, :n] = chol
        elif it == 1 or not _same(clamped, old):
            nf = free_index(clamped, idx)
            if not cholesky_lower(H, idx, nf, L):
                status = NOT_POSITIVE_DEFINITE
                break
        norm2 = 0.0
        for q in range(nf):
            norm2 += grad[idx[q]] * grad[idx[q]]
        if math.sqrt(norm2) < min_grad:
            status = SMALL_GRADIENT
            break
        sdotg = _newton_direction(H, g, x, grad, clamped, idx, nf, L, gc, b, search)
        if sdotg >= 0.0:  # round-off at the optimum (see box_qp_core)
            status = SMALL_GRADIENT
            break
        vc, found = _line_search(H, g, x, search, lo, hi, old_value, sdotg, step_dec,
                                 min_step, armijo, xc)
        if not found:
            status = STEP_TOO_SMALL
            break
        x[:] = xc
        value = vc
    status, nf = _final_free_set(H, g, x, lo, hi, status, nf, grad, clamped, old, idx, L)
    for i in range(n):
        free[i] = not clamped[i]
    return status, it, value, nf


@njit(cache=True, nogil=True)
def _newton_direction(H: FloatArray, g: FloatArray, x: FloatArray, grad: FloatArray,
                      clamped: BoolArray, idx: IntArray, nf: int, L: FloatArray,
                      gc: FloatArray, b: FloatArray, search: FloatArray) -> float:
    """Projected-Newton direction ``search`` on the free set; return ``search^T grad``.

    ``search_f = -H_ff^{-1} (g_f + H_fc x_c) - x_f`` with the factor ``L`` of ``H_ff``,
    ``search_c = 0``.
    """
    n = g.shape[0]
    for i in range(n):  # gradient with the free part of x set to zero
        s = 0.0
        for j in range(n):
            if clamped[j]:
                s += H[i, j] * x[j]
        gc[i] = g[i] + s
    for q in range(nf):
        b[q] = gc[idx[q]]
    cholesky_solve(L, nf, b)
    search[:] = 0.0
    for q in range(nf):
        search[idx[q]] = -b[q] - x[idx[q]]
    sdotg = 0.0
    for i in range(n):
        sdotg += search[i] * grad[i]
    return sdotg


@njit(cache=True, nogil=True)
def _line_search(H: FloatArray, g: FloatArray, x: FloatArray, search: FloatArray,
                 lo: FloatArray, hi: FloatArray, old_value: float, sdotg: float,
                 step_dec: float, min_step: float, armijo: float,
                 xc: FloatArray) -> tuple[float, bool]:
    """Armijo backtracking along the projected path into ``xc``; its objective value.

    The flag is False (``xc`` not accepted) when the step falls below ``min_step``.
    """
    step = 1.0
    _project(x, step, search, lo, hi, xc)
    vc = objective(H, g, xc)
    while (vc - old_value) / (step * sdotg) < armijo:
        step *= step_dec
        _project(x, step, search, lo, hi, xc)
        vc = objective(H, g, xc)
        if step < min_step:
            return vc, False
    return vc, True


@njit(cache=True, nogil=True)
def _final_free_set(H: FloatArray, g: FloatArray, x: FloatArray, lo: FloatArray,
                    hi: FloatArray, status: int, nf: int, grad: FloatArray,
                    clamped: BoolArray, old: BoolArray, idx: IntArray,
                    L: FloatArray) -> tuple[int, int]:
    """The free set ``idx[:nf]`` and its factor ``L`` consistent with the returned ``x``.

    Returns the status (:data:`NOT_POSITIVE_DEFINITE` if the new ``H_ff`` is not) and ``nf``.
    """
    if status == NOT_POSITIVE_DEFINITE:
        return status, free_index(clamped, idx)
    _gradient(H, g, x, grad)
    old[:] = clamped
    clamped_set(x, grad, lo, hi, clamped)
    if status == ALL_CLAMPED or not _same(clamped, old):
        nf = free_index(clamped, idx)
        if nf > 0 and not cholesky_lower(H, idx, nf, L):
            status = NOT_POSITIVE_DEFINITE
    return status, nf
