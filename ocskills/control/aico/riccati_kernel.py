r"""AICO's Riccati-form message passes as numba kernels over the horizon.

The same per-step equations as :mod:`ocskills.control.aico.riccati_messages` (eqs. (8.19)-
(8.26) of the ch. 8 appendix in the form that never builds ``Q_bar``):

- :func:`backward_kernel`: ``V_bar = V_{t+1} + R_{t+1}``, ``[V_*, y] = (I + V_bar Q)^{-1}
  [V_bar, v_bar]``, ``M_t = B^T V_* B + H_hat_t``, ``[-O_t, o_t] = M_t^{-1} [B^T V_* A,
  B^T y - B^T V_* a + h]``, ``V_t = A_cl^T V_* A_cl + O^T H_hat O``, ``v_t = A^T (y - V_*
  (a + B o))``;
- :func:`forward_kernel`: ``C = ((I + W_Q S_bar)^{-1} A^{-1})^T``, ``S_Q = C S_bar A^{-1}``,
  ``s_Q = C (s_bar + S_bar A^{-1} a)``, ``N = H_hat + B^T S_Q B``, ``S_t = S_Q - S_Q B N^{-1}
  B^T S_Q``, ``s_t = s_Q - S_Q B N^{-1} (B^T s_Q - h)``.

Linear systems are solved by LU with partial pivoting (:func:`~ocskills.control.dense_kernels.
lu_solve`, as LAPACK's ``dgesv`` of the reference); a singular one stops the pass and is
reported by its step and code, for the caller to raise
:class:`~ocskills.core.exceptions.SolverError`. Results agree with the reference to round-off.
"""

from __future__ import annotations

import numpy as np

from ocskills.control.dense_kernels import (
    lu_solve,
    matmul,
    matmul_tn,
    matvec,
    matvec_t,
    symmetrize,
)
from ocskills.core.numba_cache import njit
from ocskills.core.types import BoolArray, FloatArray

#: Failure codes: which system was singular.
OK, NOISE_SYSTEM, CONTROL_SYSTEM = 0, 1, 2


@njit(cache=True, nogil=True)
def _noise_filter(V_bar: FloatArray, v_bar: FloatArray, Q: FloatArray, V_star: FloatArray,
                  y: FloatArray) -> bool:
    """``[V_*, y] = (I + V_bar Q)^{-1} [V_bar, v_bar]``, ``V_*`` symmetrized; False if singular."""
    n = v_bar.shape[0]
    Mat = np.empty((n, n))
    matmul(V_bar, Q, Mat)
    for i in range(n):
        Mat[i, i] += 1.0
    rhs = np.empty((n, n + 1))
    rhs[:, :n] = V_bar
    rhs[:, n] = v_bar
    if not lu_solve(Mat, rhs):
        return False
    symmetrize(rhs[:, :n], V_star)
    y[:] = rhs[:, n]
    return True


@njit(cache=True, nogil=True)
def backward_kernel(
    r: FloatArray, R_sym: FloatArray, A: FloatArray, a: FloatArray, B: FloatArray,
    H_sym: FloatArray, h: FloatArray, Q: FloatArray, noisy: BoolArray, v: FloatArray,
    V: FloatArray, o: FloatArray, O: FloatArray, M: FloatArray,  # noqa: E741
) -> tuple[int, int]:
    """Backward messages and controller (module docstring), ``t = T-1 .. 0``.

    Shapes as :func:`~ocskills.control.aico.riccati_messages.backward_pass`; ``R_sym``,
    ``H_sym`` symmetrized, ``noisy`` (T,) whether ``Q_t != 0``; outputs ``v``, ``V``
    (zero at ``T``), ``o``, ``O``, ``M`` filled in place.

    Returns
    -------
    code, step : int, int
        :data:`OK`, or the singular system (:data:`NOISE_SYSTEM`, :data:`CONTROL_SYSTEM`) and
        its step.
    """
    T, n = a.shape
    m = B.shape[2]
    V_bar = np.empty((n, n))
    v_bar = np.empty(n)
    V_star = np.empty((n, n))
    y = np.empty(n)
    BtV = np.empty((m, n))
    Mt = np.empty((m, m))
    Mw = np.empty((m, m))
    rhs = np.empty((m, n + 1))
    BtVA = np.empty((m, n))
    tmp_m = np.empty(m)
    tmp_m2 = np.empty(m)
    A_cl = np.empty((n, n))
    VA = np.empty((n, n))
    Vt = np.empty((n, n))
    HO = np.empty((m, n))
    tmp_n = np.empty(n)
    tmp_n2 = np.empty(n)
    for t in range(T - 1, -1, -1):
        for i in range(n):
            v_bar[i] = v[t + 1, i] + r[t + 1, i]
            for j in range(n):
                V_bar[i, j] = V[t + 1, i, j] + R_sym[t + 1, i, j]
        if noisy[t]:
            if not _noise_filter(V_bar, v_bar, Q[t], V_star, y):
                return NOISE_SYSTEM, t
        else:
            V_star[:] = V_bar
            y[:] = v_bar
        Bt = B[t]
        matmul_tn(Bt, V_star, BtV)
        matmul(BtV, Bt, Mt)
        for i in range(m):
            for j in range(m):
                Mw[i, j] = Mt[i, j] + H_sym[t, i, j]
        symmetrize(Mw, Mt)
        matmul(BtV, A[t], BtVA)
        matvec_t(Bt, y, tmp_m)
        matvec(BtV, a[t], tmp_m2)
        rhs[:, :n] = BtVA
        for i in range(m):
            rhs[i, n] = (tmp_m[i] - tmp_m2[i]) + h[t, i]
        Mw[:] = Mt
        if not lu_solve(Mw, rhs):
            return CONTROL_SYSTEM, t
        for i in range(m):
            o[t, i] = rhs[i, n]
            for j in range(n):
                O[t, i, j] = -rhs[i, j]
        M[t] = Mt
        matmul(Bt, O[t], A_cl)
        for i in range(n):
            for j in range(n):
                A_cl[i, j] += A[t, i, j]
        matmul_tn(A_cl, V_star, VA)
        matmul(VA, A_cl, Vt)
        matmul(H_sym[t], O[t], HO)
        for i in range(n):
            for j in range(n):
                s = 0.0
                for c in range(m):
                    s += O[t, c, i] * HO[c, j]
                Vt[i, j] += s
        symmetrize(Vt, V[t])
        matvec(Bt, o[t], tmp_n)
        for i in range(n):
            tmp_n[i] += a[t, i]
        matvec(V_star, tmp_n, tmp_n2)
        for i in range(n):
            tmp_n2[i] = y[i] - tmp_n2[i]
        matvec_t(A[t], tmp_n2, v[t])
    return OK, 0


@njit(cache=True, nogil=True)
def forward_kernel(
    r: FloatArray, R_sym: FloatArray, A_inv: FloatArray, a: FloatArray, B: FloatArray,
    H_sym: FloatArray, h: FloatArray, W: FloatArray, s: FloatArray, S: FloatArray,
) -> tuple[int, int]:
    """Forward messages (module docstring), ``t = 1 .. T``, from ``s[0]``, ``S[0]`` (given).

    Shapes as :func:`~ocskills.control.aico.riccati_messages.forward_pass`; ``W`` (T, n, n)
    is ``A^{-1} Q A^{-T}``. Returns :data:`OK` or the singular system (:data:`NOISE_SYSTEM`:
    ``I + W_Q S_bar``, :data:`CONTROL_SYSTEM`: ``N_t``) and its step ``t``.
    """
    T, n = a.shape
    m = B.shape[2]
    S_bar = np.empty((n, n))
    s_bar = np.empty(n)
    Mat = np.empty((n, n))
    Ct = np.empty((n, n))
    CS = np.empty((n, n))
    S_Qw = np.empty((n, n))
    S_Q = np.empty((n, n))
    SA = np.empty((n, n))
    s_Q = np.empty(n)
    tmp_n = np.empty(n)
    SB = np.empty((n, m))
    N = np.empty((m, m))
    Nw = np.empty((m, m))
    rhs = np.empty((m, n + 1))
    tmp_m = np.empty(m)
    S_t = np.empty((n, n))
    for t in range(1, T + 1):
        for i in range(n):
            s_bar[i] = s[t - 1, i] + r[t - 1, i]
            for j in range(n):
                S_bar[i, j] = S[t - 1, i, j] + R_sym[t - 1, i, j]
        Ai, Bt = A_inv[t - 1], B[t - 1]
        matmul(W[t - 1], S_bar, Mat)
        for i in range(n):
            Mat[i, i] += 1.0
        Ct[:] = Ai
        if not lu_solve(Mat, Ct):  # C^T = (I + W S_bar)^{-1} A^{-1}
            return NOISE_SYSTEM, t
        matmul_tn(Ct, S_bar, CS)  # C S_bar
        matmul(CS, Ai, S_Qw)
        symmetrize(S_Qw, S_Q)
        matmul(S_bar, Ai, SA)
        matvec(SA, a[t - 1], tmp_n)
        for i in range(n):
            tmp_n[i] += s_bar[i]
        matvec_t(Ct, tmp_n, s_Q)
        matmul(S_Q, Bt, SB)
        matmul_tn(Bt, SB, Nw)
        for i in range(m):
            for j in range(m):
                Nw[i, j] += H_sym[t - 1, i, j]
        symmetrize(Nw, N)
        matvec_t(Bt, s_Q, tmp_m)
        for i in range(m):
            rhs[i, n] = tmp_m[i] - h[t - 1, i]
            for j in range(n):
                rhs[i, j] = SB[j, i]
        Nw[:] = N
        if not lu_solve(Nw, rhs):  # [N^{-1} B^T S_Q, N^{-1} (B^T s_Q - h)]
            return CONTROL_SYSTEM, t
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for c in range(m):
                    acc += SB[i, c] * rhs[c, j]
                S_t[i, j] = S_Q[i, j] - acc
            acc = 0.0
            for c in range(m):
                acc += SB[i, c] * rhs[c, n]
            s[t, i] = s_Q[i] - acc
        symmetrize(S_t, S[t])
    return OK, 0
