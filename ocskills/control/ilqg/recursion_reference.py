r"""The iLQG backward recursion as numpy / LAPACK calls per step (the reference path).

The equations are those of :mod:`ocskills.control.ilqg.backward` (Tassa, Erez & Todorov 2012,
eqs. (5), (10), (11); the box QP of Tassa, Mansard & Todorov 2014, :mod:`box_qp`); on
``z = [x, u]`` with ``F_t = [A_t, B_t]`` each step computes

.. math::

    Q_{zz} = l_{zz} + F^T (V_{xx}' F), \qquad Q_z = l_z + F^T V_x', \qquad
    [k, K] = -\tilde Q_{uu}^{-1} [Q_u, \tilde Q_{ux}],

    V_x = Q_x + K^T (Q_{uu} k + Q_u) + Q_{ux}^T k, \qquad
    V_{xx} = \operatorname{sym}\big(Q_{xx} + K^T (Q_{uu} K + Q_{ux}) + Q_{ux}^T K\big).

The implementation evaluates exactly these products and sums, in this order, so that its
results equal the plain numpy transcription bit for bit (with the same BLAS build; the tests
allow for rounding). The speed comes from what surrounds them: preallocated buffers (no
temporaries), ``ndarray.dot`` with an output array (the same ``dgemm`` / ``dgemv`` calls as
``@``, with less overhead), LAPACK ``dpotrf`` / ``dpotrs`` on the regularized ``Q_uu``, a
right-hand side that is a view of the ``Q`` buffer, per-step views built once, a bound check
on Python floats, the box QP only where the unconstrained step leaves the limits (starting
from the Cholesky factor already computed), and the expected change ``dV`` summed after the
recursion in the same order.

Two layout details matter for the bit-for-bit equality (BLAS rounds them differently
otherwise): the gains stay in the Fortran order LAPACK returns them in, and ``F^T v`` uses
the transposed view of ``F``.
"""

from __future__ import annotations

from operator import le

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.ilqg.recursion import BackwardPass, expected_change, stacked_blocks
from ocskills.control.qp.box_qp import box_qp_core
from ocskills.core.types import BoolArray, FloatArray


def _noise_step(
    Bt: FloatArray, VB: FloatArray, Vxx_next: FloatArray, u: FloatArray,
    sig_m2: FloatArray | None, sig_a2: FloatArray | None, state_cov: FloatArray | None,
    Qu: FloatArray, Quu: FloatArray, weights: FloatArray,
) -> float:
    """Noise terms of one step: ``w = sigma_m^2 diag(B^T V_xx' B)`` into ``Q_u``, ``Q_uu``.

    ``Bt`` (n_x, n_u) is ``B_t``, ``VB`` its product with ``V_xx'``; ``Qu``, ``Quu`` and
    ``weights`` are updated in place. Returns the step's share of the additive-noise cost
    ``1/2 sigma_a^2 . diag(B^T V_xx' B) + 1/2 tr(W V_xx')``.
    """
    BVB_diag = np.einsum("ij,ij->j", Bt, VB)
    const = 0.0
    if sig_m2 is not None:
        w = sig_m2 * BVB_diag
        weights[:] = w
        Qu += w * u
        diag = np.arange(Qu.shape[0])
        Quu[diag, diag] += w
    if sig_a2 is not None:
        const += 0.5 * float(sig_a2 @ BVB_diag)
    if state_cov is not None:
        const += 0.5 * float(np.einsum("ij,ji->", state_cov, Vxx_next))
    return const


def _box_step(
    H: FloatArray, Qu: FloatArray, QuxF: FloatArray, lo_t: FloatArray, hi_t: FloatArray,
    k_warm: FloatArray, chol: FloatArray | None,
) -> tuple[FloatArray, FloatArray, BoolArray] | None:
    """``(k, K, free)`` of a step whose Newton step leaves the box; ``None`` if the QP fails.

    The box QP on ``du`` within ``[lo_t, hi_t] = [lo - u, hi - u]`` from the projected warm
    start, then ``K_f = -H_ff^{-1} Q~_{ux,f}`` on the free rows and zero on the clamped ones.
    """
    res = box_qp_core(H, Qu.copy(), lo_t, hi_t, np.minimum(np.maximum(k_warm, lo_t), hi_t),
                      chol=chol)
    if not res.success:
        return None
    K_t = np.zeros((QuxF.shape[0], QuxF.shape[1]))
    if res.free.any():
        K_t[res.free] = -dpotrs(res.chol_free, QuxF[res.free], lower=1)[0]
    return res.x, K_t, res.free


def reference_recursion(
    A: FloatArray,
    B: FloatArray,
    model: QuadraticModel,
    U: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    mu: float,
    reg_type: str,
    k_warm: FloatArray | None,
    sig_m2: FloatArray | None = None,
    sig_a2: FloatArray | None = None,
    state_cov: FloatArray | None = None,
) -> BackwardPass:
    """:func:`backward_recursion` as numpy / LAPACK calls per step (the reference path).

    Arguments as :func:`backward_recursion`; the implementation notes are in the module
    docstring.
    """
    T, n_x, n_u = B.shape
    n_z = n_x + n_u
    ix, iu = slice(0, n_x), slice(n_x, n_z)
    limited = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    noisy = sig_m2 is not None or sig_a2 is not None or state_cov is not None
    F, lzz, lz = stacked_blocks(A, B, model)
    regularized = mu > 0
    # state type: mu F^T F restricted to the u-rows (mu B^T B, mu B^T A); control type: mu I
    reg_uu: FloatArray | None = None
    reg_ux: FloatArray | None = None
    if regularized and reg_type == "state":
        reg = mu * np.einsum("tiz,tiw->tzw", F, F)
        reg_uu, reg_ux = reg[:, iu, iu], reg[:, iu, ix]
    kw = np.zeros((T, n_u)) if k_warm is None else k_warm

    Vx = np.zeros((T + 1, n_x))
    Vxx = np.zeros((T + 1, n_x, n_x))
    # gains [k_t, K_t] as (1 + n_x, n_u) blocks: their transposes are the (n_u, 1 + n_x)
    # Fortran-order arrays LAPACK returns (BLAS rounds K^T v differently for the two layouts)
    kK_all = np.zeros((T, 1 + n_x, n_u))
    free = np.ones((T, n_u), dtype=bool)
    wts = np.zeros((T, n_u))
    Qu_all = np.zeros((T, n_u))  # Q_u and Q_uu k per step, for dV after the recursion
    Quu_k_all = np.zeros((T, n_u))
    const = 0.0
    Vx[T] = model.lx[T]
    Vxx[T] = 0.5 * (model.lxx[T] + model.lxx[T].T)
    # per-step buffers: the same BLAS operations as the block formulas (ndarray.dot with an
    # output array is a thinner path to the same dgemm / dgemv calls than np.matmul) without
    # temporaries. Qa = [Q_z, Q_zz], so that its u-rows [Q_u, Q_ux] are the right-hand side
    # of the gain equations.
    VF = np.empty((n_x, n_z))
    Qa = np.empty((n_z, 1 + n_z))
    FTVF = np.empty((n_z, n_z))
    FTv = np.empty(n_z)
    Hr = np.empty((n_u, n_u))
    H = np.empty((n_u, n_u))
    rhs = np.empty((n_u, 1 + n_x))
    gu = np.empty(n_u)
    gx, gx2 = np.empty(n_x), np.empty(n_x)
    G = np.empty((n_u, n_x))
    Vt, Vt2 = np.empty((n_x, n_x)), np.empty((n_x, n_x))
    Qz, Qzz = Qa[:, 0], Qa[:, 1:]
    Qx, Qu, Qxx, Quu, Qux = Qz[ix], Qz[iu], Qzz[ix, ix], Qzz[iu, iu], Qzz[iu, ix]
    Qu_rhs = Qa[iu, :1 + n_x]
    QuxT = Qux.T
    mu_I = mu * np.eye(n_u)
    add, multiply, negative = np.add, np.multiply, np.negative
    lo_l, hi_l = lo.tolist(), hi.tolist()
    # per-step views, built once (indexing a numpy array costs more than a list)
    F_l, lzz_l, lz_l, U_l = list(F), list(lzz), list(lz), list(U)
    Vx_l, Vxx_l, Quk_l = list(Vx), list(Vxx), list(Quu_k_all)
    kK_l = [m.T for m in kK_all]

    def result(failed: int | None) -> BackwardPass:
        if failed is not None:
            kK_all[failed] = 0.0  # the failed step keeps no gains
        k = np.ascontiguousarray(kK_all[:, 0, :])
        K = np.ascontiguousarray(np.swapaxes(kK_all[:, 1:, :], 1, 2))
        return BackwardPass(k, K, expected_change(k, Qu_all, Quu_k_all, failed), Vx, Vxx,
                            free, wts, const, failed)

    for t in range(T - 1, -1, -1):
        Ft, Vxn, Vxxn = F_l[t], Vx_l[t + 1], Vxx_l[t + 1]
        FtT = Ft.T
        # Q_zz = l_zz + F^T (V_xx' F), Q_z = l_z + F^T V_x'
        Vxxn.dot(Ft, VF)
        add(lzz_l[t], FtT.dot(VF, FTVF), Qzz)
        add(lz_l[t], FtT.dot(Vxn, FTv), Qz)
        if noisy:
            const += _noise_step(Ft[:, iu], VF[:, iu], Vxxn, U_l[t], sig_m2, sig_a2, state_cov,
                                 Qu, Quu, wts[t])
        QuuF, QuxF, Qrhs = Quu, Qux, Qu_rhs
        if reg_uu is not None and reg_ux is not None:
            QuuF = add(Quu, reg_uu[t], Hr)
            rhs[:, 0] = Qu
            QuxF = add(Qux, reg_ux[t], rhs[:, 1:])
            Qrhs = rhs
        elif regularized:
            QuuF = add(Quu, mu_I, Hr)
        multiply(add(QuuF, QuuF.T, H), 0.5, H)
        # unconstrained step first; the box QP only where it violates a limit
        L, info = dpotrf(H, lower=1, clean=1)
        if info != 0 and not limited:
            return result(t)
        kK = kK_l[t]
        k_t: FloatArray
        K_t: FloatArray
        inside = False
        if info == 0:
            negative(dpotrs(L, Qrhs, lower=1)[0], kK)  # [k, K] = -QuuF^-1 [Q_u, QuxF]
            k_t, K_t = kK[:, 0], kK[:, 1:]
            if limited:
                u_new = (U_l[t] + k_t).tolist()  # lo <= u + k <= hi (False for NaN)
                inside = all(map(le, lo_l, u_new)) and all(map(le, u_new, hi_l))
            else:
                inside = True
        if not inside:
            step = _box_step(H, Qu, QuxF, lo - U_l[t], hi - U_l[t], kw[t],
                             L if info == 0 else None)
            if step is None:
                return result(t)
            k_t, K_t, free[t] = step
            kK[:, 0], kK[:, 1:] = k_t, K_t
        Quu_k = Quu.dot(k_t, Quk_l[t])
        Qu_all[t] = Qu
        # V_x = Q_x + K^T (Q_uu k + Q_u) + Q_ux^T k
        Vx_t = Vx_l[t]
        add(Qx, K_t.T.dot(add(Quu_k, Qu, gu), gx), Vx_t)
        add(Vx_t, k_t.dot(Qux, gx2), Vx_t)
        # V_xx = sym(Q_xx + K^T (Q_uu K + Q_ux) + Q_ux^T K)
        add(Qxx, K_t.T.dot(add(Quu.dot(K_t, G), Qux, G), Vt), Vt)
        add(Vt, QuxT.dot(K_t, Vt2), Vt)
        Vxx_t = Vxx_l[t]
        multiply(add(Vt, Vt.T, Vxx_t), 0.5, Vxx_t)  # round-off asymmetry would grow
    return result(None)
