r"""AICO's message passes in the direct ``Q_bar`` form of eqs. (8.18)-(8.24).

The transition with the controls integrated out (eq. (8.18)) and the forward (eqs. (8.19)-
(8.21)) and backward (eqs. (8.22)-(8.24)) message updates as the thesis prints them (with the
corrections listed under each function's *Notes*), per step (:func:`forward_update`,
:func:`backward_update`, batched over ``...``) and over a whole horizon
(:func:`forward_messages`, :func:`backward_messages`). Notation as in
:mod:`ocskills.control.aico.gaussian_messages`.

Both horizon passes are one recursion (:func:`_message_recursion`): the forward message is the
backward message of the time-reversed model ``x_t = A_t^{-1} x_{t+1} - A_t^{-1} a_hat_t`` with
noise ``W_t = A_t^{-1} Q_bar_t A_t^{-T}``.

For small control costs ``Q_bar = Q + B H_hat^{-1} B^T`` is huge and ``I + Q_bar V_bar``
numerically singular; AICO itself uses the Riccati forms of
:mod:`ocskills.control.aico.riccati_messages`, which compute the same messages without ``Q_bar``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.linalg import lapack

from ocskills.control.aico.batched_linalg import matvec as _mv
from ocskills.control.aico.batched_linalg import solve as _solve
from ocskills.control.aico.batched_linalg import solve_vec as _solve_vec
from ocskills.control.aico.batched_linalg import sym as _sym
from ocskills.control.aico.batched_linalg import transpose as _t
from ocskills.core.exceptions import SolverError
from ocskills.core.types import FloatArray


class Transition(NamedTuple):
    """Transition with the controls integrated out, eq. (8.18).

    Attributes
    ----------
    a_hat : ndarray, shape (..., n_x)
        ``a_t + B_t H_hat_t^{-1} h_t``.
    Q_bar : ndarray, shape (..., n_x, n_x)
        ``Q_t + B_t H_hat_t^{-1} B_t^T``.
    """

    a_hat: FloatArray
    Q_bar: FloatArray


def integrated_transition(
    A: FloatArray, a: FloatArray, B: FloatArray, H_hat: FloatArray, h: FloatArray, Q: FloatArray
) -> Transition:
    r"""Integrate the controls out of the transition, eq. (8.18).

    .. math:: \int N(x' | A x + a + B u, Q) \, N[u | h, \hat H] \, du
              = N(x' | A x + \hat a, \bar Q), \quad
              \hat a = a + B \hat H^{-1} h, \quad \bar Q = Q + B \hat H^{-1} B^T

    (``u ~ N(H_hat^{-1} h, H_hat^{-1})`` pushed through the linear map, plus noise ``Q``).

    Parameters
    ----------
    A : ndarray, shape (..., n_x, n_x)
    a : ndarray, shape (..., n_x)
        Affine term of the linearized dynamics (eq. (8.12)).
    B : ndarray, shape (..., n_x, n_u)
    H_hat : ndarray, shape (..., n_u, n_u)
        Control precision (must be positive definite).
    h : ndarray, shape (..., n_u)
    Q : ndarray, shape (..., n_x, n_x)
        Process-noise covariance ``Q_t``.

    Notes
    -----
    The text after eq. (8.18) writes ``a_hat_t = a_t + B_t H_t^{-1} h_t``; eq. (8.18) itself
    (and the propagation rule) gives ``H_hat_t^{-1}``, which is used.
    """
    Hinv_Bt = _solve(H_hat, _t(B), "control precision H_hat_t")
    Hinv_h = _solve_vec(H_hat, h, "control precision H_hat_t")
    return Transition(a + _mv(B, Hinv_h), _sym(Q + B @ Hinv_Bt))


def _message_update(
    p: FloatArray,
    P: FloatArray,
    r: FloatArray,
    R: FloatArray,
    G: FloatArray,
    N: FloatArray,
    offset: FloatArray,
    what: str,
) -> tuple[FloatArray, FloatArray]:
    r"""One step of the message recursion for the transition ``x' = G x + offset`` (noise ``N``).

    With ``P_bar = sym(P + R)``, ``p_bar = p + r`` and ``C = [(I + N P_bar)^{-1} G]^T``:
    ``P' = sym(C P_bar G)``, ``p' = C (p_bar - P_bar offset)`` (the Woodbury form of
    ``\int N(x' | G x + offset, N) N[x' | p_bar, P_bar] dx'``, batched over ``...``);
    :func:`backward_update` as is, :func:`forward_update` on the time-reversed model.

    Returns
    -------
    p', P' : ndarray, shape (..., n_x), (..., n_x, n_x)

    Raises
    ------
    SolverError
        If some ``I + N P_bar`` is singular (named ``what``).
    """
    P_bar = _sym(P + R)
    p_bar = p + r
    n = P_bar.shape[-1]
    C = _t(_solve(np.eye(n) + N @ P_bar, G, what))
    return _mv(C, p_bar - _mv(P_bar, offset)), _sym(C @ P_bar @ G)


def forward_update(
    s: FloatArray,
    S: FloatArray,
    r: FloatArray,
    R: FloatArray,
    A_inv: FloatArray,
    a_hat: FloatArray,
    Q_bar: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r"""One forward message update ``alpha_{t-1} -> alpha_t``, eqs. (8.9), (8.19)-(8.21).

    ``alpha_t(x) = \int N(x | A x' + \hat a, \bar Q) N[x' | \bar s, \bar S] dx'`` with
    ``S_bar = S_{t-1} + R_{t-1}``, ``s_bar = s_{t-1} + r_{t-1}`` (all step-``t-1`` quantities):

    .. math::

        S_t &= (A^{-T} - K_s) \bar S A^{-1}, \\
        s_t &= (A^{-T} - K_s) (\bar s + \bar S A^{-1} \hat a), \\
        K_s &= A^{-T} \bar S (\bar S + A^T \bar Q^{-1} A)^{-1},

    evaluated as ``A^{-T} - K_s = A^{-T} (I + \bar S W)^{-1}`` with
    ``W = A^{-1} \bar Q A^{-T}`` (Woodbury), which needs no ``Q_bar^{-1}``. In moment form this
    is ``S_t^{-1} = A \bar S^{-1} A^T + \bar Q``, ``S_t^{-1} s_t = A \bar S^{-1} \bar s + \hat a``.

    Parameters
    ----------
    s, S : ndarray, shape (..., n_x), (..., n_x, n_x)
        ``alpha_{t-1}``.
    r, R : ndarray, shape (..., n_x), (..., n_x, n_x)
        ``phi_{t-1}``.
    A_inv : ndarray, shape (..., n_x, n_x)
        ``A_{t-1}^{-1}`` (:func:`~ocskills.control.aico.gaussian_messages.invert_transition`).
    a_hat, Q_bar : ndarray
        :class:`Transition` of step ``t - 1``.

    Returns
    -------
    s_t : ndarray, shape (..., n_x)
    S_t : ndarray, shape (..., n_x, n_x)

    Notes
    -----
    Deviations from the printed equations, all derived from eq. (8.9) with eq. (8.18):

    - (8.19), (8.21) print ``S_{t-1}``; eq. (8.9) multiplies in ``phi_{t-1}``, so it is
      ``S_bar_{t-1} = S_{t-1} + R_{t-1}`` (as ``s_bar_{t-1}`` in (8.20)).
    - (8.21) prints ``A^{-T} Q_bar^{-1} A^{-1}`` inside the inverse; the propagation rule gives
      ``A^T Q_bar^{-1} A`` (the printed form is wrong unless ``A`` is orthogonal; scalar check:
      ``S_t = 1 / (a^2 / S_bar + q)``).
    - (8.20) adds ``B H_hat^{-1} h`` to ``a_hat``, which already contains it; it enters once.
    """
    # C = A^{-T} - K_s = A^{-T} (I + S_bar W)^{-1} = [(I + W S_bar)^{-1} A^{-1}]^T: the
    # backward update of the time-reversed model x = A^{-1} x' - A^{-1} a_hat with noise W
    W = A_inv @ Q_bar @ _t(A_inv)
    return _message_update(s, S, r, R, A_inv, W, -_mv(A_inv, a_hat),
                           "I + S_bar W (forward message)")


def _message_recursion(
    p_start: FloatArray,
    P_start: FloatArray,
    r: FloatArray,
    R: FloatArray,
    G: FloatArray,
    N: FloatArray,
    offset: FloatArray,
    backward: bool,
    what: str,
) -> tuple[FloatArray, FloatArray]:
    r"""The message recursion shared by :func:`backward_messages` and :func:`forward_messages`.

    For the transition ``x_i = G_k x_j + offset_k`` with noise ``N_k`` (``backward``: ``i = k``,
    ``j = k + 1``, from ``p_T, P_T``; forward: ``i = k + 1``, ``j = k``, from ``p_0, P_0``),
    with ``P_bar = P_j + R_j``, ``p_bar = p_j + r_j``:

    .. math::

        C = [(I + N_k \bar P)^{-1} G_k]^T, \quad P_i = C \bar P G_k, \quad
        p_i = C (\bar p - \bar P \, \mathrm{offset}_k),

    one LAPACK ``dgesv`` per step; ``P_i`` exactly symmetric.

    Parameters
    ----------
    p_start, P_start : ndarray, shape (n_x,), (n_x, n_x)
        The first message of the recursion (``P_start`` symmetrised).
    r, R : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Task messages.
    G, N : ndarray, shape (T, n_x, n_x)
        Transition matrices and noise covariances of every step.
    offset : ndarray, shape (T, n_x)
        Affine terms of every step.
    backward : bool
        Run ``t = T .. 0`` (else ``t = 0 .. T``).
    what : str
        Name of ``I + N P_bar`` in the error message.

    Returns
    -------
    p : ndarray, shape (T + 1, n_x)
    P : ndarray, shape (T + 1, n_x, n_x)

    Raises
    ------
    SolverError
        If some ``I + N_k P_bar`` is singular.
    """
    T, n = offset.shape
    p = np.zeros((T + 1, n))
    P = np.zeros((T + 1, n, n))
    first = T if backward else 0
    p[first], P[first] = p_start, _sym(np.asarray(P_start, dtype=np.float64))
    eye = np.eye(n)
    # P_i is symmetrised below, so sym(P_j + R_j) = P_j + sym(R_j)
    # (bitwise for an exactly symmetric R, as task_message builds it)
    R_sym = _sym(np.asarray(R, dtype=np.float64))
    for k in range(T - 1, -1, -1) if backward else range(T):
        j, i = (k + 1, k) if backward else (k, k + 1)
        P_bar = P[j] + R_sym[j]
        p_bar = p[j] + r[j]
        _, _, X, info = lapack.dgesv(eye + N[k] @ P_bar, G[k])
        if info != 0:
            raise SolverError(f"AICO: {what} is singular")
        C = np.ascontiguousarray(X).T  # the memory layout of np.linalg.solve's result
        Pt = C @ P_bar @ G[k]
        P[i] = 0.5 * (Pt + Pt.T)
        p[i] = _mv(C, p_bar - _mv(P_bar, offset[k]))
    return p, P


def forward_messages(
    s0: FloatArray,
    S0: FloatArray,
    r: FloatArray,
    R: FloatArray,
    A_inv: FloatArray,
    a_hat: FloatArray,
    Q_bar: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r"""All forward messages ``alpha_t = N[x | s_t, S_t]``, ``t = 0 .. T``, from ``alpha_0``.

    The recursion of :func:`forward_update` (eqs. (8.19)-(8.21)) over a whole horizon with
    ``W_t = A_t^{-1} Q_bar_t A_t^{-T}`` for all steps at once: the backward recursion
    (:func:`_message_recursion`) of the time-reversed model ``x_t = A_t^{-1} x_{t+1} -
    A_t^{-1} a_hat_t`` with noise ``W_t``, i.e. ``C = [(I + W S_bar)^{-1} A^{-1}]^T``,
    ``S_t = C S_bar A^{-1}``, ``s_t = C (s_bar + S_bar A^{-1} a_hat)``; equal to calling
    :func:`forward_update` step by step up to rounding.

    Parameters
    ----------
    s0, S0 : ndarray, shape (n_x,), (n_x, n_x)
        ``alpha_0`` (symmetric ``S0``, e.g. ``S_0 = 1e10 I``, ``s_0 = S_0 x_0``).
    r, R : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Task messages ``phi_t`` (step ``T`` is not used).
    A_inv : ndarray, shape (T, n_x, n_x)
        :func:`~ocskills.control.aico.gaussian_messages.invert_transition` of every step.
    a_hat, Q_bar : ndarray, shape (T, n_x), (T, n_x, n_x)
        :class:`Transition` of every step.

    Returns
    -------
    s : ndarray, shape (T + 1, n_x)
    S : ndarray, shape (T + 1, n_x, n_x)

    Raises
    ------
    SolverError
        If some ``I + W_t S_bar_t`` is singular.
    """
    W = A_inv @ Q_bar @ _t(A_inv)
    return _message_recursion(s0, S0, r, R, A_inv, W, -_mv(A_inv, a_hat), False,
                              "I + S_bar W (forward message)")


def backward_update(
    v_next: FloatArray,
    V_next: FloatArray,
    r_next: FloatArray,
    R_next: FloatArray,
    A: FloatArray,
    a_hat: FloatArray,
    Q_bar: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r"""One backward message update ``beta_{t+1} -> beta_t``, eqs. (8.10), (8.22)-(8.24).

    ``beta_t(x) = \int N(x' | A x + \hat a, \bar Q) N[x' | \bar v, \bar V] dx'`` with
    ``V_bar = V_{t+1} + R_{t+1}``, ``v_bar = v_{t+1} + r_{t+1}``:

    .. math::

        V_t &= (A^T - K_v) \bar V A, \\
        v_t &= (A^T - K_v) (\bar v - \bar V \hat a), \\
        K_v &= A^T \bar V (\bar V + \bar Q^{-1})^{-1},

    evaluated as ``A^T - K_v = A^T (I + \bar V \bar Q)^{-1}`` (Woodbury), which needs neither
    ``Q_bar^{-1}`` nor ``V_bar^{-1}`` (``V_bar_T = R_T`` may be singular, ``Q`` may be 0). For
    ``Q = 0`` this is the Riccati recursion of the cost ``x^T R x + u^T H u``:
    ``V_bar_t`` is the cost-to-go Hessian in the thesis' no-1/2 convention.

    Parameters
    ----------
    v_next, V_next : ndarray, shape (..., n_x), (..., n_x, n_x)
        ``beta_{t+1}``.
    r_next, R_next : ndarray, shape (..., n_x), (..., n_x, n_x)
        ``phi_{t+1}``.
    A : ndarray, shape (..., n_x, n_x)
        ``A_t``.
    a_hat, Q_bar : ndarray
        :class:`Transition` of step ``t``.

    Returns
    -------
    v_t : ndarray, shape (..., n_x)
    V_t : ndarray, shape (..., n_x, n_x)

    Notes
    -----
    Deviation from the printed (8.23): it subtracts ``V_bar (a_hat + B H_hat^{-1} h)``; since
    ``a_hat`` already contains ``B H_hat^{-1} h`` (eq. (8.18)) the correct term is
    ``V_bar a_hat``.
    """
    # C = A^T - K_v = A^T (I + V_bar Q_bar)^{-1} = [(I + Q_bar V_bar)^{-1} A]^T
    return _message_update(v_next, V_next, r_next, R_next, A, Q_bar, a_hat,
                           "I + Q_bar V_bar (backward message)")


def backward_messages(
    r: FloatArray,
    R: FloatArray,
    A: FloatArray,
    a_hat: FloatArray,
    Q_bar: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r"""All backward messages ``beta_t = N[x | v_t, V_t]``, ``t = T .. 0``, from ``beta_T = 1``.

    The recursion of :func:`backward_update` (eqs. (8.22)-(8.24)) over a whole horizon,
    ``v_T = 0``, ``V_T = 0`` (:func:`_message_recursion` with ``G = A``, ``N = Q_bar``,
    ``offset = a_hat``); equal to calling :func:`backward_update` step by step up to
    rounding.

    Parameters
    ----------
    r, R : ndarray, shape (T + 1, n_x), (T + 1, n_x, n_x)
        Task messages ``phi_t`` (step 0 is not used).
    A : ndarray, shape (T, n_x, n_x)
    a_hat, Q_bar : ndarray, shape (T, n_x), (T, n_x, n_x)
        :class:`Transition` of every step.

    Returns
    -------
    v : ndarray, shape (T + 1, n_x)
    V : ndarray, shape (T + 1, n_x, n_x)

    Raises
    ------
    SolverError
        If some ``I + Q_bar_t V_bar_t`` is singular.
    """
    n = a_hat.shape[-1]
    return _message_recursion(np.zeros(n), np.zeros((n, n)), r, R, A, Q_bar, a_hat, True,
                              "I + Q_bar V_bar (backward message)")
