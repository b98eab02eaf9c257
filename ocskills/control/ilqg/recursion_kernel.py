r"""The iLQG backward recursion with its box QPs as one numba kernel over the horizon.

Per step ``t = T-1 .. 0`` the equations of :mod:`ocskills.control.ilqg.recursion` (Tassa, Erez
& Todorov 2012, eqs. (5), (10), (11); Tassa, Mansard & Todorov 2014 for the box), on
``z = [x, u]`` with ``F_t = [A_t, B_t]``:

.. math::

    Q_{zz} = l_{zz} + F^T (V_{xx}' F), \qquad Q_z = l_z + F^T V_x', \qquad
    [k, K] = -\tilde Q_{uu}^{-1} [Q_u, \tilde Q_{ux}],

    V_x = Q_x + K^T (Q_{uu} k + Q_u) + Q_{ux}^T k, \qquad
    V_{xx} = \operatorname{sym}\big(Q_{xx} + K^T (Q_{uu} K + Q_{ux}) + Q_{ux}^T K\big),

with the same noise terms, regularization, unconstrained step first and the box QP
(:mod:`~ocskills.control.qp.box_qp_kernel`) only where that step leaves the limits. The
products are plain loops summed in index order (BLAS sums the same terms in its own order),
so results agree with the reference recursion to round-off.
"""

from __future__ import annotations

import numpy as np

from ocskills.control.dense_kernels import (
    cholesky_lower,
    cholesky_solve,
    matmul,
    matmul_tn,
    matvec_t,
    symmetrize,
)
from ocskills.control.qp.box_qp_kernel import box_qp_kernel
from ocskills.core.numba_cache import njit
from ocskills.core.types import BoolArray, FloatArray, IntArray

#: Settings of the box QPs inside the backward pass (the defaults of ``box_qp``).
QP_SETTINGS = (100, 1e-10, 1e-14, 0.6, 1e-22, 0.1)


@njit(cache=True, nogil=True)
def _q_terms(Ft: FloatArray, lzz: FloatArray, lz: FloatArray, Vx: FloatArray,
             Vxx: FloatArray, VF: FloatArray, Qzz: FloatArray, Qz: FloatArray) -> None:
    """``VF = V_xx' F``, ``Q_zz = l_zz + F^T VF``, ``Q_z = l_z + F^T V_x'``."""
    matmul(Vxx, Ft, VF)
    matmul_tn(Ft, VF, Qzz)
    matvec_t(Ft, Vx, Qz)
    n_z = Ft.shape[1]
    for i in range(n_z):
        for j in range(n_z):
            Qzz[i, j] = lzz[i, j] + Qzz[i, j]
        Qz[i] = lz[i] + Qz[i]


@njit(cache=True, nogil=True)
def _value_update(Qz: FloatArray, Qzz: FloatArray, k: FloatArray, K: FloatArray,
                  Quu_k: FloatArray, Vx: FloatArray, Vxx: FloatArray) -> None:
    """``Q_uu k``, ``V_x`` and ``V_xx`` of the step (module docstring; ``Q`` unregularized)."""
    n_u, n_x = K.shape
    for a in range(n_u):
        s = 0.0
        for b in range(n_u):
            s += Qzz[n_x + a, n_x + b] * k[b]
        Quu_k[a] = s
    for i in range(n_x):
        s = 0.0
        for a in range(n_u):
            s += K[a, i] * (Quu_k[a] + Qz[n_x + a])
        s2 = 0.0
        for a in range(n_u):
            s2 += k[a] * Qzz[n_x + a, i]
        Vx[i] = (Qz[i] + s) + s2
    G = np.empty((n_u, n_x))
    for a in range(n_u):
        for j in range(n_x):
            s = 0.0
            for b in range(n_u):
                s += Qzz[n_x + a, n_x + b] * K[b, j]
            G[a, j] = s + Qzz[n_x + a, j]
    Vt = np.empty((n_x, n_x))
    for i in range(n_x):
        for j in range(n_x):
            s = 0.0
            for a in range(n_u):
                s += K[a, i] * G[a, j]
            s2 = 0.0
            for a in range(n_u):
                s2 += Qzz[n_x + a, i] * K[a, j]
            Vt[i, j] = (Qzz[i, j] + s) + s2
    symmetrize(Vt, Vxx)


@njit(cache=True, nogil=True)
def _noise_terms(Ft: FloatArray, VF: FloatArray, Vxx: FloatArray, Ut: FloatArray,
                 sig_m2: FloatArray, sig_a2: FloatArray, W: FloatArray, has_m: bool,
                 has_a: bool, has_w: bool, Qz: FloatArray, Qzz: FloatArray,
                 wts: FloatArray) -> float:
    """Add the multiplicative-noise terms to ``Q_u``, ``Q_uu``; return the constant's share."""
    n_x, n_z = Ft.shape
    n_u = n_z - n_x
    const = 0.0
    bvb = np.empty(n_u)
    for j in range(n_u):
        s = 0.0
        for i in range(n_x):
            s += Ft[i, n_x + j] * VF[i, n_x + j]
        bvb[j] = s
    if has_m:
        for j in range(n_u):
            w = sig_m2[j] * bvb[j]
            wts[j] = w
            Qz[n_x + j] += w * Ut[j]
            Qzz[n_x + j, n_x + j] += w
    if has_a:
        s = 0.0
        for j in range(n_u):
            s += sig_a2[j] * bvb[j]
        const += 0.5 * s
    if has_w:
        s = 0.0
        for i in range(n_x):
            for j in range(n_x):
                s += W[i, j] * Vxx[j, i]
        const += 0.5 * s
    return const


@njit(cache=True, nogil=True)
def _regularized(Ft: FloatArray, Qzz: FloatArray, mu: float, state_reg: bool,
                 H: FloatArray, QuxF: FloatArray) -> None:
    """``H = sym(Q~_uu)`` and ``Q~_ux``: ``+ mu I`` (control type) or ``+ mu F^T F`` rows."""
    n_x, n_z = Ft.shape
    n_u = n_z - n_x
    Hr = np.empty((n_u, n_u))
    for a in range(n_u):
        for j in range(n_x):
            QuxF[a, j] = Qzz[n_x + a, j]
        for b in range(n_u):
            Hr[a, b] = Qzz[n_x + a, n_x + b]
    if mu > 0.0 and state_reg:
        for a in range(n_u):
            for j in range(n_z):
                s = 0.0
                for c in range(n_x):
                    s += Ft[c, n_x + a] * Ft[c, j]
                if j < n_x:
                    QuxF[a, j] += mu * s
                else:
                    Hr[a, j - n_x] += mu * s
    elif mu > 0.0:
        for a in range(n_u):
            Hr[a, a] += mu
    symmetrize(Hr, H)


@njit(cache=True, nogil=True)
def backward_kernel(
    F: FloatArray, lzz: FloatArray, lz: FloatArray, U: FloatArray, lo: FloatArray,
    hi: FloatArray, mu: float, state_reg: bool, kw: FloatArray, sig_m2: FloatArray,
    sig_a2: FloatArray, W: FloatArray, has_m: bool, has_a: bool, has_w: bool,
    k: FloatArray, K: FloatArray, Vx: FloatArray, Vxx: FloatArray, free: BoolArray,
    wts: FloatArray, Qu_all: FloatArray, Quu_k_all: FloatArray,
) -> tuple[int, float]:
    """Run the recursion from ``V_x[T]``, ``V_xx[T]`` (set by the caller) down to ``t = 0``.

    Shapes: ``F`` (T, n_x, n_z), ``lzz`` (T, n_z, n_z), ``lz`` (T, n_z), ``U``, ``kw``
    (T, n_u), ``lo``, ``hi``, ``sig_m2``, ``sig_a2`` (n_u,), ``W`` (n_x, n_x); outputs ``k``,
    ``wts``, ``Qu_all``, ``Quu_k_all`` (T, n_u), ``K`` (T, n_u, n_x), ``Vx`` (T + 1, n_x),
    ``Vxx`` (T + 1, n_x, n_x), ``free`` (T, n_u), zero-initialized (``free`` True).

    Returns
    -------
    failed, const : int, float
        The step whose ``Q~_uu`` (or box QP) failed, -1 on success; the additive-noise cost.
    """
    T, n_x, n_z = F.shape
    n_u = n_z - n_x
    limited = False
    for a in range(n_u):
        if np.isfinite(lo[a]) or np.isfinite(hi[a]):
            limited = True
    VF = np.empty((n_x, n_z))
    Qzz = np.empty((n_z, n_z))
    Qz = np.empty(n_z)
    H = np.empty((n_u, n_u))
    QuxF = np.empty((n_u, n_x))
    L = np.empty((n_u, n_u))
    Lf = np.empty((n_u, n_u))
    rhs = np.empty(n_u)
    lo_t = np.empty(n_u)
    hi_t = np.empty(n_u)
    x = np.empty(n_u)
    qfree = np.empty(n_u, dtype=np.bool_)
    idx = np.arange(n_u)
    fidx = np.empty(n_u, dtype=np.int64)
    max_iter, min_grad, min_rel, step_dec, min_step, armijo = QP_SETTINGS
    const = 0.0
    for t in range(T - 1, -1, -1):
        Ft = F[t]
        _q_terms(Ft, lzz[t], lz[t], Vx[t + 1], Vxx[t + 1], VF, Qzz, Qz)
        const += _noise_terms(Ft, VF, Vxx[t + 1], U[t], sig_m2, sig_a2, W, has_m, has_a,
                              has_w, Qz, Qzz, wts[t])
        _regularized(Ft, Qzz, mu, state_reg, H, QuxF)
        ok = cholesky_lower(H, idx, n_u, L)
        if not ok and not limited:
            return t, const
        inside = False
        if ok:
            _gains(L, n_u, Qz[n_x:], QuxF, idx, n_u, rhs, k[t], K[t])
            inside = True
            for a in range(n_u):
                u_new = U[t, a] + k[t, a]
                if not (lo[a] <= u_new and u_new <= hi[a]):  # False for NaN
                    inside = False
        if not inside:
            for a in range(n_u):
                lo_t[a] = lo[a] - U[t, a]
                hi_t[a] = hi[a] - U[t, a]
                x[a] = min(max(kw[t, a], lo_t[a]), hi_t[a])
            status, _, _, nf = box_qp_kernel(
                H, Qz[n_x:].copy(), lo_t, hi_t, x, L, ok, max_iter, min_grad, min_rel,
                step_dec, min_step, armijo, qfree, Lf, fidx)
            if status < 1:
                k[t] = 0.0
                K[t] = 0.0
                return t, const
            k[t] = x
            K[t] = 0.0
            if nf > 0:
                _gains_free(Lf, nf, QuxF, fidx, rhs, K[t])
            free[t] = qfree
        Qu_all[t] = Qz[n_x:]
        _value_update(Qz, Qzz, k[t], K[t], Quu_k_all[t], Vx[t], Vxx[t])
    return -1, const


@njit(cache=True, nogil=True)
def _gains(L: FloatArray, n: int, Qu: FloatArray, QuxF: FloatArray, idx: IntArray, nf: int,
           rhs: FloatArray, k: FloatArray, K: FloatArray) -> None:
    """``[k, K] = -(L L^T)^{-1} [Q_u, Q~_ux]`` (all dimensions free)."""
    for a in range(n):
        rhs[a] = Qu[a]
    cholesky_solve(L, n, rhs)
    for a in range(n):
        k[a] = -rhs[a]
    _gains_free(L, nf, QuxF, idx, rhs, K)


@njit(cache=True, nogil=True)
def _gains_free(L: FloatArray, nf: int, QuxF: FloatArray, idx: IntArray, rhs: FloatArray,
                K: FloatArray) -> None:
    """``K_f = -H_ff^{-1} Q~_{ux,f}`` on the free rows ``idx[:nf]`` (others untouched)."""
    n_x = QuxF.shape[1]
    for j in range(n_x):
        for q in range(nf):
            rhs[q] = QuxF[idx[q], j]
        cholesky_solve(L, nf, rhs)
        for q in range(nf):
            K[idx[q], j] = -rhs[q]
