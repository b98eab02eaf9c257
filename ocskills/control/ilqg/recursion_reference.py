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


class _Buffers:
    """Per-step buffers of :func:`reference_recursion` and the products that fill them.

    The same BLAS operations as the block formulas (``ndarray.dot`` with an output array is a
    thinner path to the same ``dgemm`` / ``dgemv`` calls than ``np.matmul``) without
    temporaries. ``Qa = [Q_z, Q_zz]``, so that its u-rows ``[Q_u, Q_ux]`` are the right-hand
    side of the gain equations.
    """

    def __init__(self, n_x: int, n_u: int, mu: float) -> None:
        n_z = n_x + n_u
        ix, iu = slice(0, n_x), slice(n_x, n_z)
        self.VF = np.empty((n_x, n_z))
        self.Qa = np.empty((n_z, 1 + n_z))
        self.FTVF = np.empty((n_z, n_z))
        self.FTv = np.empty(n_z)
        self.Hr = np.empty((n_u, n_u))
        self.H = np.empty((n_u, n_u))
        self.rhs = np.empty((n_u, 1 + n_x))
        self.gu = np.empty(n_u)
        self.gx, self.gx2 = np.empty(n_x), np.empty(n_x)
        self.G = np.empty((n_u, n_x))
        self.Vt, self.Vt2 = np.empty((n_x, n_x)), np.empty((n_x, n_x))
        self.Qz, self.Qzz = self.Qa[:, 0], self.Qa[:, 1:]
        self.Qx, self.Qu = self.Qz[ix], self.Qz[iu]
        self.Qxx, self.Quu, self.Qux = self.Qzz[ix, ix], self.Qzz[iu, iu], self.Qzz[iu, ix]
        self.Qu_rhs = self.Qa[iu, :1 + n_x]
        self.QuxT = self.Qux.T
        self.mu_I = mu * np.eye(n_u)

    def q_terms(self, Ft: FloatArray, Vxn: FloatArray, Vxxn: FloatArray, lzz: FloatArray,
                lz: FloatArray) -> None:
        """``Q_zz = l_zz + F^T (V_xx' F)``, ``Q_z = l_z + F^T V_x'`` (``VF = V_xx' F`` kept)."""
        FtT = Ft.T
        Vxxn.dot(Ft, self.VF)
        np.add(lzz, FtT.dot(self.VF, self.FTVF), self.Qzz)
        np.add(lz, FtT.dot(Vxn, self.FTv), self.Qz)

    def regularized(self, reg_uu: FloatArray | None, reg_ux: FloatArray | None,
                    regularized: bool) -> tuple[FloatArray, FloatArray]:
        """``H = sym(Q~_uu)`` into :attr:`H`; return ``Q~_ux`` and the gains' right-hand side.

        State type (``reg_uu``, ``reg_ux`` given): ``+ mu B^T B``, ``+ mu B^T A``; control type
        (``regularized`` only): ``+ mu I``.
        """
        add, Quu, H = np.add, self.Quu, self.H
        QuuF, QuxF, Qrhs = Quu, self.Qux, self.Qu_rhs
        if reg_uu is not None and reg_ux is not None:
            QuuF = add(Quu, reg_uu, self.Hr)
            self.rhs[:, 0] = self.Qu
            QuxF = add(self.Qux, reg_ux, self.rhs[:, 1:])
            Qrhs = self.rhs
        elif regularized:
            QuuF = add(Quu, self.mu_I, self.Hr)
        np.multiply(add(QuuF, QuuF.T, H), 0.5, H)
        return QuxF, Qrhs

    def value_update(self, k_t: FloatArray, K_t: FloatArray, Quu_k: FloatArray,
                     Vx_t: FloatArray, Vxx_t: FloatArray) -> None:
        """``Q_uu k`` into ``Quu_k``, ``V_x`` and ``V_xx`` of the step (module docstring)."""
        add, Quu, Qux = np.add, self.Quu, self.Qux
        Quu.dot(k_t, Quu_k)
        # V_x = Q_x + K^T (Q_uu k + Q_u) + Q_ux^T k
        add(self.Qx, K_t.T.dot(add(Quu_k, self.Qu, self.gu), self.gx), Vx_t)
        add(Vx_t, k_t.dot(Qux, self.gx2), Vx_t)
        # V_xx = sym(Q_xx + K^T (Q_uu K + Q_ux) + Q_ux^T K)
        Vt = self.Vt
        add(self.Qxx, K_t.T.dot(add(Quu.dot(K_t, self.G), Qux, self.G), Vt), Vt)
        add(Vt, self.QuxT.dot(K_t, self.Vt2), Vt)
        np.multiply(add(Vt, Vt.T, Vxx_t), 0.5, Vxx_t)  # round-off asymmetry would grow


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
    b = _Buffers(n_x, n_u, mu)
    Qu, Quu, H = b.Qu, b.Quu, b.H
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
        b.q_terms(Ft, Vxn, Vxxn, lzz_l[t], lz_l[t])
        if noisy:
            const += _noise_step(Ft[:, iu], b.VF[:, iu], Vxxn, U_l[t], sig_m2, sig_a2,
                                 state_cov, Qu, Quu, wts[t])
        QuxF, Qrhs = b.regularized(None if reg_uu is None else reg_uu[t],
                                   None if reg_ux is None else reg_ux[t], regularized)
        # unconstrained step first; the box QP only where it violates a limit
        L, info = dpotrf(H, lower=1, clean=1)
        if info != 0 and not limited:
            return result(t)
        kK = kK_l[t]
        k_t: FloatArray
        K_t: FloatArray
        inside = False
        if info == 0:
            np.negative(dpotrs(L, Qrhs, lower=1)[0], kK)  # [k, K] = -QuuF^-1 [Q_u, QuxF]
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
        Qu_all[t] = Qu
        b.value_update(k_t, K_t, Quk_l[t], Vx_l[t], Vxx_l[t])
    return result(None)
