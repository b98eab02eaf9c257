r"""The per-step recursion of the iLQG backward pass on validated arrays (the hot path).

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
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.qp.box_qp import box_qp_core
from ocskills.core.types import BoolArray, FloatArray


class BackwardPass(NamedTuple):
    """Output of :func:`~ocskills.control.ilqg.backward.backward_pass`.

    Attributes
    ----------
    k : ndarray, shape (T, n_u)
        Feed-forward steps ``du_t`` (the optimal open-loop change of ``u_t``).
    K : ndarray, shape (T, n_u, n_x)
        Feedback gains on ``dx_t`` (zero rows for clamped controls).
    dV : ndarray, shape (2,)
        ``(sum_t k^T Q_u, sum_t 1/2 k^T Q_uu k)``: expected change
        ``alpha dV[0] + alpha^2 dV[1]`` of the cost for the step ``alpha k``.
    Vx : ndarray, shape (T + 1, n_x)
    Vxx : ndarray, shape (T + 1, n_x, n_x)
        Value-function derivatives.
    free : ndarray of bool, shape (T, n_u)
        Controls not clamped at a limit.
    noise_weights : ndarray, shape (T, n_u)
        ``w_t`` of the multiplicative noise (zeros without it): the noise adds
        ``1/2 sum_t w_t . u_t^2`` to the expected cost.
    noise_constant : float
        Expected cost of the additive noise, ``1/2 sum_t tr(W_t V_xx')``.
    failed_step : int or None
        Step at which ``Q_uu`` (regularized) was not positive definite; ``None`` on success.
    """

    k: FloatArray
    K: FloatArray
    dV: FloatArray
    Vx: FloatArray
    Vxx: FloatArray
    free: BoolArray
    noise_weights: FloatArray
    noise_constant: float
    failed_step: int | None


def _stacked_blocks(
    A: FloatArray, B: FloatArray, model: QuadraticModel
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``F = [A, B]`` (T, n_x, n_z), ``l_zz`` (T, n_z, n_z) and ``l_z`` (T, n_z), ``z = [x, u]``."""
    T, n_x, n_u = B.shape
    F = np.concatenate([A, B], axis=2)
    lzz = np.empty((T, n_x + n_u, n_x + n_u))
    lzz[:, :n_x, :n_x] = model.lxx[:T]
    lzz[:, n_x:, n_x:] = model.luu
    lzz[:, n_x:, :n_x] = model.lux
    lzz[:, :n_x, n_x:] = np.swapaxes(model.lux, 1, 2)
    lz = np.concatenate([model.lx[:T], model.lu], axis=1)
    return F, lzz, lz


def expected_change(k: FloatArray, Qu: FloatArray, Quu_k: FloatArray,
                    failed: int | None) -> FloatArray:
    """``dV = (sum_t k^T Q_u, sum_t 1/2 k^T Q_uu k)`` over the steps done, from ``t = T-1`` down.

    ``k``, ``Qu`` and ``Quu_k`` (T, n_u); a failed pass sums the steps after ``failed`` only.
    """
    done = 0 if failed is None else failed + 1
    ks = k[done:, None, :]
    d0 = np.matmul(ks, Qu[done:, :, None])[::-1, 0, 0]
    d1 = np.matmul(0.5 * ks, Quu_k[done:, :, None])[::-1, 0, 0]
    return np.array([np.cumsum(d0)[-1] if d0.size else 0.0,
                     np.cumsum(d1)[-1] if d1.size else 0.0])


def backward_recursion(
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
    compiled: bool = True,
) -> BackwardPass:
    r"""The backward pass on validated float64 arrays (no input checks: the hot path).

    Parameters
    ----------
    A : ndarray, shape (T, n_x, n_x)
    B : ndarray, shape (T, n_x, n_u)
        Dynamics Jacobians.
    model : QuadraticModel
        Cost derivatives of the shapes documented there (float64).
    U : ndarray, shape (T, n_u)
        Nominal controls, inside ``[lo, hi]``.
    lo, hi : ndarray, shape (n_u,)
        Control limits (``-inf`` / ``inf`` for none).
    mu : float
        Regularization ``>= 0``.
    reg_type : {"control", "state"}
        Add ``mu I`` to ``Q_uu``, or use ``V_xx' + mu I`` inside ``Q_uu`` and ``Q_ux``
        (Tassa 2012 eq. (10)).
    k_warm : ndarray, shape (T, n_u), optional
        Warm start of the box QPs (default 0; projected onto the box).
    sig_m2, sig_a2 : ndarray, shape (n_u,), optional
        Variances of the multiplicative and additive control noise (see
        :mod:`ocskills.control.ilqg.backward`).
    state_cov : ndarray, shape (n_x, n_x), optional
        Covariance ``W`` of the additive state noise.
    compiled : bool
        Run the numba kernel of :mod:`~ocskills.control.ilqg.recursion_kernel` (default), or
        the numpy / LAPACK reference loop of this module; they agree to round-off.

    Returns
    -------
    BackwardPass
        On failure (``failed_step`` set) the arrays hold the steps done so far.
    """
    if compiled:
        return _compiled_recursion(A, B, model, U, lo, hi, mu, reg_type, k_warm, sig_m2,
                                   sig_a2, state_cov)
    return reference_recursion(A, B, model, U, lo, hi, mu, reg_type, k_warm, sig_m2, sig_a2,
                               state_cov)


def _compiled_recursion(
    A: FloatArray, B: FloatArray, model: QuadraticModel, U: FloatArray, lo: FloatArray,
    hi: FloatArray, mu: float, reg_type: str, k_warm: FloatArray | None,
    sig_m2: FloatArray | None, sig_a2: FloatArray | None, state_cov: FloatArray | None,
) -> BackwardPass:
    """:func:`backward_recursion` through the numba kernel (imported on first use)."""
    from ocskills.control.ilqg.recursion_kernel import backward_kernel

    T, n_x, n_u = B.shape
    F, lzz, lz = _stacked_blocks(A, B, model)
    Vx = np.zeros((T + 1, n_x))
    Vxx = np.zeros((T + 1, n_x, n_x))
    Vx[T] = model.lx[T]
    Vxx[T] = 0.5 * (model.lxx[T] + model.lxx[T].T)
    k, K = np.zeros((T, n_u)), np.zeros((T, n_u, n_x))
    free = np.ones((T, n_u), dtype=bool)
    wts, Qu, Quu_k = np.zeros((T, n_u)), np.zeros((T, n_u)), np.zeros((T, n_u))
    none_u = np.zeros(n_u)
    failed, const = backward_kernel(
        F, lzz, lz, np.ascontiguousarray(U), lo, hi, float(mu), reg_type == "state",
        np.zeros((T, n_u)) if k_warm is None else np.ascontiguousarray(k_warm),
        none_u if sig_m2 is None else sig_m2, none_u if sig_a2 is None else sig_a2,
        np.zeros((n_x, n_x)) if state_cov is None else np.ascontiguousarray(state_cov),
        sig_m2 is not None, sig_a2 is not None, state_cov is not None,
        k, K, Vx, Vxx, free, wts, Qu, Quu_k)
    fail = None if failed < 0 else int(failed)
    return BackwardPass(k, K, expected_change(k, Qu, Quu_k, fail), Vx, Vxx, free, wts,
                        float(const), fail)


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
    diag_u = np.arange(n_u)
    limited = bool(np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)))
    noisy = sig_m2 is not None or sig_a2 is not None or state_cov is not None
    F, lzz, lz = _stacked_blocks(A, B, model)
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
            BVB_diag = np.einsum("ij,ij->j", Ft[:, iu], VF[:, iu])
            if sig_m2 is not None:
                w = sig_m2 * BVB_diag
                wts[t] = w
                Qu += w * U_l[t]
                Quu[diag_u, diag_u] += w
            if sig_a2 is not None:
                const += 0.5 * float(sig_a2 @ BVB_diag)
            if state_cov is not None:
                const += 0.5 * float(np.einsum("ij,ji->", state_cov, Vxxn))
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
            lo_t, hi_t = lo - U_l[t], hi - U_l[t]
            res = box_qp_core(H, Qu.copy(), lo_t, hi_t,
                              np.minimum(np.maximum(kw[t], lo_t), hi_t),
                              chol=L if info == 0 else None)
            if not res.success:
                return result(t)
            k_t = res.x
            K_t = np.zeros((n_u, n_x))
            if res.free.any():
                K_t[res.free] = -dpotrs(res.chol_free, QuxF[res.free], lower=1)[0]
            kK[:, 0], kK[:, 1:] = k_t, K_t
            free[t] = res.free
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
