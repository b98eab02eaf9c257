r"""AICO's message passes in Riccati (Joseph) form: exact at tiny control costs.

The backward messages and the feedback controller of eqs. (8.22)-(8.26) and the forward messages
of eqs. (8.19)-(8.21), computed without forming ``Q_bar = Q + B H_hat^{-1} B^T`` or
``H_hat^{-1}`` (algebraically the same messages as the direct transcriptions in
:mod:`ocskills.control.aico.qbar_messages`, which lose digits when ``H_hat`` is tiny). Used by
:func:`ocskills.control.aico.sweep.message_sweep`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from ocskills.control.aico.batched_linalg import matvec as _mv
from ocskills.control.aico.batched_linalg import solve as _solve
from ocskills.control.aico.batched_linalg import solve_vec as _solve_vec
from ocskills.control.aico.batched_linalg import sym as _sym
from ocskills.control.aico.batched_linalg import transpose as _t
from ocskills.control.aico.gaussian_messages import Controller
from ocskills.core.exceptions import SolverError
from ocskills.core.types import BoolArray, FloatArray

#: The singular systems of the passes by failure code (see ``riccati_kernel``).
_SINGULAR_BACKWARD = {1: "AICO: I + V_bar Q (backward pass) is singular",
                      2: "AICO: M_t = H_hat + B^T V_* B (backward pass) is singular"}
_FORWARD_SYSTEMS = {1: "I + S_bar W_Q (forward pass)", 2: "H_hat + B^T S_Q B (forward pass)"}
_SINGULAR_FORWARD = {code: f"AICO: {what} is singular" for code, what in _FORWARD_SYSTEMS.items()}


def _contiguous(x: FloatArray) -> FloatArray:
    """A C-contiguous float64 array (``x`` itself if it is one) for the kernels."""
    return np.ascontiguousarray(x, dtype=np.float64)


def backward_pass(
    r: FloatArray,
    R: FloatArray,
    A: FloatArray,
    a: FloatArray,
    B: FloatArray,
    H_hat: FloatArray,
    h: FloatArray,
    Q: FloatArray,
    compiled: bool = True,
) -> tuple[FloatArray, FloatArray, Controller]:
    r"""Backward messages and controller in Riccati form, without ``Q_bar`` or ``H_hat^{-1}``.

    The same ``beta_t = N[x | v_t, V_t]`` as :func:`backward_messages` (eqs. (8.22)-(8.24))
    and the same controller as :func:`feedback_controller` (eqs. (8.25), (8.26)) for every
    ``t = T-1 .. 0``, from ``beta_T = 1``. With ``V_bar = V_{t+1} + R_{t+1}``, ``v_bar =
    v_{t+1} + r_{t+1}`` and the controller's quantities

    .. math::

        G &= (I + \bar V Q)^{-1}, \quad V_* = G \bar V, \quad y = G \bar v, \quad
        M_t = B^T V_* B + \hat H_t, \\
        O_t &= -M_t^{-1} B^T V_* A_t, \quad o_t = M_t^{-1} (B^T y - B^T V_* a_t + h_t),

    the factorisation ``I + V_bar Q_bar = (I + V_bar Q)(I + V_* B H_hat^{-1} B^T)`` and the
    Woodbury identity ``(I + V_* B H_hat^{-1} B^T)^{-1} = I - V_* B M^{-1} B^T`` turn the
    backward message into

    .. math::

        V_t &= (A_t + B_t O_t)^T V_* (A_t + B_t O_t) + O_t^T \hat H_t O_t
             \;(= A^T V_* (A + B O_t)), \\
        v_t &= A_t^T \bigl(y - V_* (a_t + B_t o_t)\bigr),

    the Riccati recursion (Joseph form, positive semi-definite by construction). It equals
    eqs. (8.22)-(8.24) with ``a_hat`` and ``Q_bar`` of eq. (8.18) exactly in exact arithmetic,
    but never forms ``Q_bar = Q + B H_hat^{-1} B^T``: for small control costs (``H_hat`` down
    to 1e-9, Table 8.7) ``Q_bar`` is huge and ``I + Q_bar V_bar`` numerically singular, while
    ``M_t`` stays a positive definite ``n_u x n_u`` matrix of the size of ``B^T V_* B``.
    ``Q`` only enters through ``I + V_bar Q`` (process noise, small).

    Parameters
    ----------
    r, R : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Task messages ``phi_t`` (step 0 is not used).
    A : ndarray, shape (T, n_x, n_x)
    a : ndarray, shape (T, n_x)
        Plain affine term of the linearized dynamics (eq. (8.12)).
    B : ndarray, shape (T, n_x, n_u)
    H_hat, h : ndarray, shape (T, n_u, n_u), (T, n_u)
        Control priors (eq. (8.17)).
    Q : ndarray, shape (T, n_x, n_x)
        Process noise ``Q_t``.
    compiled : bool
        Run the numba kernel of :mod:`~ocskills.control.aico.riccati_kernel` (default) or the
        numpy / LAPACK loop of this function (the reference); they agree to round-off.

    Returns
    -------
    v : ndarray, shape (T + 1, n_x)
    V : ndarray, shape (T + 1, n_x, n_x)
        Backward messages (``v_T = 0``, ``V_T = 0``), exactly symmetric ``V_t``.
    controller : Controller
        ``o (T, n_u)``, ``O (T, n_u, n_x)``, ``M (T, n_u, n_u)``; per step the same formulas
        as :func:`feedback_controller`.

    Raises
    ------
    SolverError
        If some ``I + V_bar_t Q_t`` or ``M_t`` is singular.
    """
    T, n = a.shape
    m = B.shape[-1]
    v = np.zeros((T + 1, n))
    V = np.zeros((T + 1, n, n))
    o = np.zeros((T, m))
    O = np.zeros((T, m, n))  # noqa: E741 - the thesis' symbol
    M = np.zeros((T, m, m))
    R_sym = _sym(np.asarray(R, dtype=np.float64))
    H_sym = _sym(np.asarray(H_hat, dtype=np.float64))
    noisy = np.any(Q != 0.0, axis=(-2, -1))  # Q_t = 0: G = I, V_* = V_bar, y = v_bar
    if compiled:
        from ocskills.control.aico import riccati_kernel as rk

        c = _contiguous
        code, _ = rk.backward_kernel(c(r), R_sym, c(A), c(a), c(B), H_sym, c(h), c(Q), noisy,
                                     v, V, o, O, M)
        if code != rk.OK:
            raise SolverError(_SINGULAR_BACKWARD[code])
    else:
        _backward_reference(r, R_sym, A, a, B, H_sym, h, Q, noisy, v, V, o, O, M)
    return v, V, Controller(o, O, M)


def _backward_reference(
    r: FloatArray, R_sym: FloatArray, A: FloatArray, a: FloatArray, B: FloatArray,
    H_sym: FloatArray, h: FloatArray, Q: FloatArray, noisy: BoolArray, v: FloatArray,
    V: FloatArray, o: FloatArray, O: FloatArray, M: FloatArray,  # noqa: E741
) -> None:
    """The loop of :func:`backward_pass` as numpy / LAPACK calls (the reference path).

    Arguments as :func:`~ocskills.control.aico.riccati_kernel.backward_kernel`; outputs
    filled in place.

    Raises
    ------
    SolverError
        If some ``I + V_bar_t Q_t`` or ``M_t`` is singular.
    """
    T, n = a.shape
    eye = np.eye(n)
    for t in range(T - 1, -1, -1):
        V_bar = V[t + 1] + R_sym[t + 1]
        v_bar = v[t + 1] + r[t + 1]
        if noisy[t]:
            # [V_*, y] = (I + V_bar Q)^{-1} [V_bar, v_bar] in one LAPACK call
            _, _, X, info = lapack.dgesv(eye + V_bar @ Q[t], np.column_stack([V_bar, v_bar]))
            if info != 0:
                raise SolverError(_SINGULAR_BACKWARD[1])
            V_star, y = 0.5 * (X[:, :n] + X[:, :n].T), X[:, n]
        else:
            V_star, y = V_bar, v_bar
        Bt = B[t].T
        BtV = Bt @ V_star
        Mt = BtV @ B[t] + H_sym[t]
        Mt = 0.5 * (Mt + Mt.T)
        # [-O_t, o_t] = M_t^{-1} [B^T V_* A, B^T y - B^T V_* a + h] in one LAPACK call
        rhs = np.column_stack([BtV @ A[t], Bt @ y - BtV @ a[t] + h[t]])
        _, _, X, info = lapack.dgesv(Mt, rhs)
        if info != 0:
            raise SolverError(_SINGULAR_BACKWARD[2])
        O[t], o[t], M[t] = -X[:, :n], X[:, n], Mt
        A_cl = A[t] + B[t] @ O[t]
        Vt = A_cl.T @ V_star @ A_cl + O[t].T @ H_sym[t] @ O[t]
        V[t] = 0.5 * (Vt + Vt.T)
        v[t] = A[t].T @ (y - V_star @ (a[t] + B[t] @ o[t]))


def forward_pass(
    s0: FloatArray,
    S0: FloatArray,
    r: FloatArray,
    R: FloatArray,
    A_inv: FloatArray,
    a: FloatArray,
    B: FloatArray,
    H_hat: FloatArray,
    h: FloatArray,
    Q: FloatArray,
    compiled: bool = True,
) -> tuple[FloatArray, FloatArray]:
    r"""Forward messages ``alpha_t``, ``t = 0 .. T``, without ``Q_bar`` or ``H_hat^{-1}``.

    The same ``alpha_t = N[x | s_t, S_t]`` as :func:`forward_messages` (eqs. (8.19)-(8.21)),
    i.e. ``S_t^{-1} = A S_bar^{-1} A^T + Q + B H_hat^{-1} B^T`` and ``S_t^{-1} s_t = A S_bar^{-1}
    s_bar + a + B H_hat^{-1} h``, in two stages: the propagation through ``A`` with the noise
    ``Q`` (the form of :func:`forward_update` with ``W_Q = A^{-1} Q A^{-T}`` instead of ``W``),

    .. math::

        C &= A^{-T} (I + \bar S W_Q)^{-1}, \quad S_Q = C \bar S A^{-1}, \quad
        s_Q = C (\bar s + \bar S A^{-1} a),

    then the integrated control ``u ~ N(H_hat^{-1} h, H_hat^{-1})`` by the Woodbury identity
    with ``N_t = \hat H + B^T S_Q B``:

    .. math::

        S_t = S_Q - S_Q B N_t^{-1} B^T S_Q, \qquad
        s_t = s_Q - S_Q B N_t^{-1} (B^T s_Q - h).

    For small control costs ``Q_bar`` is huge and ``I + S_bar W`` of :func:`forward_messages`
    numerically singular (``S_0 = 1e10 I``); here only the ``n_u x n_u`` matrix ``N_t`` is
    solved.

    Parameters
    ----------
    s0, S0 : ndarray, shape (n_x,), (n_x, n_x)
        ``alpha_0``.
    r, R : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Task messages (step ``T`` is not used).
    A_inv : ndarray, shape (T, n_x, n_x)
        :func:`invert_transition` of every step.
    a, B : ndarray, shape (T, n_x), (T, n_x, n_u)
        Plain affine term and control matrix of eq. (8.12).
    H_hat, h : ndarray, shape (T, n_u, n_u), (T, n_u)
        Control priors (eq. (8.17)).
    Q : ndarray, shape (T, n_x, n_x)
        Process noise.
    compiled : bool
        Run the numba kernel of :mod:`~ocskills.control.aico.riccati_kernel` (default) or the
        numpy loop of this function (the reference); they agree to round-off.

    Returns
    -------
    s : ndarray, shape (T + 1, n_x)
    S : ndarray, shape (T + 1, n_x, n_x)
        Exactly symmetric ``S_t``.

    Raises
    ------
    SolverError
        If some ``I + S_bar W_Q`` or ``N_t`` is singular.
    """
    T, n = a.shape
    s = np.zeros((T + 1, n))
    S = np.zeros((T + 1, n, n))
    s[0], S[0] = s0, _sym(np.asarray(S0, dtype=np.float64))
    R_sym = _sym(np.asarray(R, dtype=np.float64))
    H_sym = _sym(np.asarray(H_hat, dtype=np.float64))
    W = A_inv @ Q @ _t(A_inv)
    if compiled:
        from ocskills.control.aico import riccati_kernel as rk

        c = _contiguous
        code, _ = rk.forward_kernel(c(r), R_sym, c(A_inv), c(a), c(B), H_sym, c(h), c(W), s, S)
        if code != rk.OK:
            raise SolverError(_SINGULAR_FORWARD[code])
        return s, S
    _forward_steps(s, S, r, R_sym, A_inv, a, B, H_sym, h, W)
    return s, S


def _forward_steps(s: FloatArray, S: FloatArray, r: FloatArray, R_sym: FloatArray,
                   A_inv: FloatArray, a: FloatArray, B: FloatArray, H_sym: FloatArray,
                   h: FloatArray, W: FloatArray) -> None:
    """The numpy loop of :func:`forward_pass` (the reference), filling ``s[1:]``, ``S[1:]``."""
    eye = np.eye(a.shape[1])
    for t in range(1, a.shape[0] + 1):
        S_bar = S[t - 1] + R_sym[t - 1]
        s_bar = s[t - 1] + r[t - 1]
        Ai, Bt = A_inv[t - 1], B[t - 1]
        C = _t(_solve(eye + W[t - 1] @ S_bar, Ai, _FORWARD_SYSTEMS[1]))
        S_Q = _sym(C @ S_bar @ Ai)
        s_Q = _mv(C, s_bar + _mv(S_bar @ Ai, a[t - 1]))
        SB = S_Q @ Bt
        N = _sym(H_sym[t - 1] + Bt.T @ SB)
        S_t = S_Q - SB @ _solve(N, SB.T, _FORWARD_SYSTEMS[2])
        S[t] = 0.5 * (S_t + S_t.T)
        s[t] = s_Q - SB @ _solve_vec(N, _mv(Bt.T, s_Q) - h[t - 1], _FORWARD_SYSTEMS[2])
