r"""Gaussian messages of Approximate Inference Control (AICO) with torque limits, ch. 8 appendix.

Pure functions for one step of each message update of the thesis' AICO extension (Toussaint
2009, with the linear control term ``h_t`` of eq. (8.17)). Every function accepts single
matrices or stacks of them over leading axes (``...``).

Notation (canonical form ``N[x | a, A] \propto exp(-1/2 x^T A x + x^T a)``):

- forward message ``alpha_t = N[x | s_t, S_t]``, backward message ``beta_t = N[x | v_t, V_t]``,
  task message ``phi_t = N[x | r_t, R_t]`` (eq. (8.13)), control prior
  ``P(u_t) = N[u | h_t, H_hat_t]`` (eq. (8.17));
- bars: ``S_bar = S + R``, ``s_bar = s + r`` (message times task message at the same step),
  likewise ``V_bar = V + R``, ``v_bar = v + r``;
- linearized dynamics ``x_{t+1} = A_t x_t + a_t + B_t u_t + w_t``, ``w_t ~ N(0, Q_t)``
  (eq. (8.12)); integrated over ``u_t`` they give ``N(x_{t+1} | A_t x_t + a_hat_t, Q_bar_t)``
  with ``a_hat_t = a_t + B_t H_hat_t^{-1} h_t`` and ``Q_bar_t = Q_t + B_t H_hat_t^{-1} B_t^T``
  (eq. (8.18)).

The cost convention is the thesis' ``c_t = x^T R_t x - 2 r_t^T x + u^T H_t u - 2 h_t^T u``;
with ``P(z_t | x_t) = N[x | r_t, R_t]`` and ``P(u_t) = N[u | h_t, H_t]`` (eqs. (8.13), (8.14))
the product of the potentials is ``exp(-c_t / 2)``, i.e. inference runs at temperature 2; the
posterior mode and, for ``Q -> 0``, the controller are those of the cost itself.

Where the printed equations differ from the result of applying the Gaussian propagation rule
to eq. (8.18), the mathematically correct version is implemented; each function lists its
deviations under *Notes*. The forms used are algebraically identical to the (corrected)
printed ones but need neither ``Q_bar^{-1}`` nor ``S_bar^{-1}`` / ``V_bar^{-1}``, so they stay
defined for ``Q = 0`` and singular task precisions.

Modules: this one holds the notation, the task messages and control priors with the limit
terms, the controller and the beliefs; the ``Q_bar`` forms of eqs. (8.18)-(8.24)
(:func:`integrated_transition`, :func:`forward_update`, :func:`forward_messages`,
:func:`backward_update`, :func:`backward_messages`) live in
:mod:`ocskills.control.aico.qbar_messages` and are re-exported here.

Small control costs: ``Q_bar = Q + B H_hat^{-1} B^T`` is ~``1 / H`` (up to 1e9 for the control
costs of Table 8.7), and the ``Q_bar`` forms lose accuracy (``I + Q_bar V_bar`` numerically
singular). :func:`~ocskills.control.aico.riccati_messages.backward_pass` (backward messages and
controller together, the Riccati recursion) and
:func:`~ocskills.control.aico.riccati_messages.forward_pass` (noise ``Q`` first, then the
integrated control by the Woodbury identity) compute the same messages from ``a, B, H_hat, h,
Q`` without forming ``Q_bar`` or ``H_hat^{-1}``; AICO uses them. The ``Q_bar`` forms are kept
as the direct transcription of eqs. (8.19)-(8.24).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ocskills.control.aico.batched_linalg import matvec as _mv
from ocskills.control.aico.batched_linalg import solve as _solve
from ocskills.control.aico.batched_linalg import solve_vec as _solve_vec
from ocskills.control.aico.batched_linalg import sym as _sym
from ocskills.control.aico.batched_linalg import transpose as _t
from ocskills.control.aico.qbar_messages import (
    Transition,
    backward_messages,
    backward_update,
    forward_messages,
    forward_update,
    integrated_transition,
)
from ocskills.control.costs.limit_costs import box_limit_model, box_penalty
from ocskills.core.exceptions import SolverError
from ocskills.core.types import FloatArray

__all__ = [
    "MAX_CONDITION",
    "ControlPrior",
    "Controller",
    "Transition",
    "backward_messages",
    "backward_update",
    "belief",
    "control_prior",
    "feedback_controller",
    "forward_messages",
    "forward_update",
    "integrated_transition",
    "invert_transition",
    "limit_penalty",
    "state_limit_message",
    "task_message",
]


#: Largest condition number of ``A_t`` accepted by the forward message (it needs ``A_t^{-1}``).
MAX_CONDITION = 1e12


class ControlPrior(NamedTuple):
    """Control prior ``P(u_t) = N[u_t | h_t, H_hat_t]`` of eq. (8.17).

    Attributes
    ----------
    H_hat : ndarray, shape (..., n_u, n_u)
        ``H_t + H^U_t + H^L_t``.
    h : ndarray, shape (..., n_u)
        ``h^c_t + H^U_t u_max + H^L_t u_min`` (``h^c_t`` the cost's own linear term).
    upper_active, lower_active : ndarray of bool, shape (..., n_u)
        Diagonals of ``H^U_t`` / ``H^L_t`` that are non-zero.
    """

    H_hat: FloatArray
    h: FloatArray
    upper_active: NDArray[np.bool_]
    lower_active: NDArray[np.bool_]


class Controller(NamedTuple):
    """Feedback controller ``u_t = o_t + O_t x_t`` of eqs. (8.25), (8.26).

    Attributes
    ----------
    o : ndarray, shape (..., n_u)
    O : ndarray, shape (..., n_u, n_x)
    M : ndarray, shape (..., n_u, n_u)
        ``B^T V_* B + H_hat``; ``M^{-1}`` is the covariance of ``P(u_t | x_t)``.
    """

    o: FloatArray
    O: FloatArray  # noqa: E741 - the thesis' symbol
    M: FloatArray


def task_message(
    lxx: FloatArray, lx: FloatArray, x_hat: FloatArray
) -> tuple[FloatArray, FloatArray]:
    r"""Task message ``phi_t = N[x | r_t, R_t]`` of eq. (8.13) from a cost expansion.

    A second-order expansion ``c(x) ~ c + l_x^T (x - x_hat) + 1/2 (x - x_hat)^T l_xx (x - x_hat)``
    written as ``x^T R x - 2 r^T x + const`` gives ``R = l_xx / 2`` and
    ``r = (l_xx x_hat - l_x) / 2``. The same map turns ``(l_uu, l_u, u_hat)`` into the control
    cost ``(H_t, h^c_t)``.

    Parameters
    ----------
    lxx : ndarray, shape (..., n, n)
    lx : ndarray, shape (..., n)
    x_hat : ndarray, shape (..., n)
        Expansion point.

    Returns
    -------
    R : ndarray, shape (..., n, n)
    r : ndarray, shape (..., n)
    """
    R = 0.5 * _sym(lxx)
    r = 0.5 * (_mv(lxx, x_hat) - lx)
    return R, r


def _weights(weight: float | FloatArray, n: int) -> FloatArray:
    return np.broadcast_to(np.asarray(weight, dtype=np.float64), (n,))


def control_prior(
    H: FloatArray,
    h: FloatArray,
    u: FloatArray,
    u_min: FloatArray,
    u_max: FloatArray,
    weight: float | FloatArray,
) -> ControlPrior:
    r"""Control prior with torque limits, eq. (8.17).

    The limit cost ``(u - u_max)^T H^U (u - u_max) + (u - u_min)^T H^L (u - u_min)`` with
    diagonal ``H^U``/``H^L`` equal to ``weight`` where the current ``u_t`` exceeds the bound
    (zero elsewhere) adds to the control cost ``u^T H u - 2 h^T u``:

    .. math:: \hat H_t = H_t + H^U_t + H^L_t, \qquad
              h_t = h^c_t + H^U_t u_{max} + H^L_t u_{min}.

    Parameters
    ----------
    H : ndarray, shape (..., n_u, n_u)
        Quadratic control cost ``H_t`` (``l_uu / 2``).
    h : ndarray, shape (..., n_u)
        The cost's own linear control term ``h^c_t`` (``(l_uu u_hat - l_u) / 2``).
    u : ndarray, shape (..., n_u)
        Current controls ``u_t`` that decide the active sets.
    u_min, u_max : ndarray, shape (n_u,)
        Torque limits (``-inf``/``inf`` for none).
    weight : float or ndarray, shape (n_u,)
        Penalty weight (diagonal of ``H^U``, ``H^L`` where active) [cost / unit(u)^2].

    Notes
    -----
    The active-set matrices come from :func:`ocskills.control.costs.limit_costs.box_limit_model`
    (strictly outside a bound is active). Passing a
    :class:`~ocskills.control.costs.limit_costs.TorqueLimitCost` as part of the cost instead gives
    the same ``H_hat_t, h_t`` through :func:`task_message`.
    The thesis writes ``h_t = u_max^T H^U_t + u_min^T H^L_t`` for a control cost without
    linear term; a cost with its own linear term ``h^c_t`` (a non-zero reference or expansion
    point) adds it.
    """
    lm = box_limit_model(u, u_min, u_max, _weights(weight, u.shape[-1]))
    H_hat = _sym(H) + np.einsum("...i,ij->...ij", lm.H, np.eye(u.shape[-1]))
    h_out = h + lm.h
    up, lo = lm.upper > 0, lm.lower > 0
    return ControlPrior(H_hat, h_out, up, lo)


def state_limit_message(
    R: FloatArray,
    r: FloatArray,
    x: FloatArray,
    x_min: FloatArray,
    x_max: FloatArray,
    weight: float | FloatArray,
) -> tuple[FloatArray, FloatArray]:
    r"""Add the joint-limit cost ``c^q_t`` to the task message ``phi_t`` (ch. 8 appendix).

    ``(x - x_max)^T R^U (x - x_max) + (x - x_min)^T R^L (x - x_min)`` with diagonal
    ``R^U``/``R^L`` equal to ``weight`` where the current ``x_t`` exceeds the bound: ``R_t +=
    R^U + R^L``, ``r_t += R^U x_max + R^L x_min``. As the thesis notes, the message equations
    stay the same because ``phi_t`` already has a linear term.

    Parameters
    ----------
    R, r : ndarray, shape (..., n_x, n_x), (..., n_x)
        Task message of eq. (8.13).
    x : ndarray, shape (..., n_x)
        Current states ``x_t`` that decide the active sets.
    x_min, x_max : ndarray, shape (n_x,)
        State limits (``-inf``/``inf`` for unlimited entries, e.g. the velocities).
    weight : float or ndarray, shape (n_x,)
        Penalty weight [cost / unit(x)^2].

    Returns
    -------
    R, r : ndarray
        The task message with the active limit terms added.
    """
    lm = box_limit_model(x, x_min, x_max, _weights(weight, x.shape[-1]))
    R_out = R + np.einsum("...i,ij->...ij", lm.H, np.eye(x.shape[-1]))
    r_out = r + lm.h
    return R_out, r_out


def limit_penalty(
    value: FloatArray, low: FloatArray, high: FloatArray, weight: float | FloatArray
) -> FloatArray:
    """Value of the active limit penalties ``sum_i w_i (value_i - bound_i)^2`` per step, (...,)."""
    w = _weights(weight, value.shape[-1])
    flat = value.reshape(-1, value.shape[-1])
    return box_penalty(flat, low, high, w).reshape(value.shape[:-1])


def invert_transition(A: FloatArray) -> FloatArray:
    """``A_t^{-1}``, needed by the forward message (eqs. (8.19)-(8.21)).

    Raises
    ------
    SolverError
        If some ``A_t`` is singular or its condition number exceeds :data:`MAX_CONDITION`
        (discretized mechanical systems have invertible ``A_t``; a singular one means the
        forward messages, and hence the beliefs, are not defined in this canonical form).
    """
    cond = np.linalg.cond(A)
    bad = ~np.isfinite(cond) | (cond > MAX_CONDITION)
    if np.any(bad):
        idx = np.argwhere(np.atleast_1d(bad))[0].tolist()
        raise SolverError(
            f"AICO forward message needs an invertible A_t; A at index {idx} has condition "
            f"number {np.atleast_1d(cond)[tuple(idx)]:.3g} > {MAX_CONDITION:.0e} "
            "(disable the beliefs with compute_beliefs=False to plan without them)"
        )
    return np.asarray(np.linalg.inv(A), dtype=np.float64)


def feedback_controller(
    v_next: FloatArray,
    V_next: FloatArray,
    r_next: FloatArray,
    R_next: FloatArray,
    A: FloatArray,
    a: FloatArray,
    B: FloatArray,
    H_hat: FloatArray,
    h: FloatArray,
    Q: FloatArray,
) -> Controller:
    r"""Feedback controller ``u_t = o_t + O_t x_t``, eqs. (8.25), (8.26).

    The mean of ``P(u_t | x_t) \propto N[u | h, \hat H] \int N(x' | A x + a + B u, Q)
    N[x' | \bar v, \bar V] dx'`` with ``V_bar = V_{t+1} + R_{t+1}``, ``v_bar = v_{t+1} +
    r_{t+1}``:

    .. math::

        V_* &= (Q + \bar V^{-1})^{-1}, \quad M_t = B^T V_* B + \hat H_t, \\
        o_t &= M_t^{-1} (B^T V_* \bar V^{-1} \bar v - B^T V_* a_t + h_t), \\
        O_t &= -M_t^{-1} B^T V_* A_t,

    evaluated as ``V_* = (I + V_bar Q)^{-1} V_bar`` and ``V_* V_bar^{-1} = (I + V_bar Q)^{-1}``
    so that a singular ``V_bar`` is allowed. ``P(u_t | x_t)`` has covariance ``M_t^{-1}``.

    Parameters
    ----------
    v_next, V_next, r_next, R_next : ndarray
        ``beta_{t+1}`` and ``phi_{t+1}``.
    A, a, B : ndarray
        Linearized dynamics of step ``t`` (eq. (8.12)); ``a`` is the plain affine term.
    H_hat, h : ndarray
        Control prior of step ``t`` (eq. (8.17)).
    Q : ndarray, shape (..., n_x, n_x)
        Process noise ``Q_t``.

    Notes
    -----
    The printed intermediate ``P(u_t | x_t)`` uses ``a_hat_t``; with ``u_t`` not integrated
    out, the transition mean is ``A x + a + B u`` and ``h_t`` enters through the prior only, so
    (8.25) with the plain ``a_t`` is correct (using ``a_hat_t`` would count ``h_t`` twice).
    """
    V_bar = _sym(V_next + R_next)
    v_bar = v_next + r_next
    n = V_bar.shape[-1]
    Lhs = np.eye(n) + V_bar @ Q
    V_star = _sym(_solve(Lhs, V_bar, "I + V_bar Q (controller)"))
    y = _solve_vec(Lhs, v_bar, "I + V_bar Q (controller)")  # V_* V_bar^{-1} v_bar
    Bt = _t(B)
    M = _sym(Bt @ V_star @ B + H_hat)
    O = -_solve(M, Bt @ V_star @ A, "M_t (controller)")  # noqa: E741
    o = _solve_vec(M, _mv(Bt, y) - _mv(Bt @ V_star, a) + h, "M_t (controller)")
    return Controller(o, O, M)


def belief(
    s: FloatArray, S: FloatArray, v: FloatArray, V: FloatArray, r: FloatArray, R: FloatArray
) -> tuple[FloatArray, FloatArray]:
    r"""Belief ``b_t = alpha_t beta_t phi_t`` (eq. (8.8)) in moment form.

    Mean ``(S + V + R)^{-1} (s + v + r)``, covariance ``(S + V + R)^{-1}``.

    Returns
    -------
    mean : ndarray, shape (..., n_x)
    cov : ndarray, shape (..., n_x, n_x)
    """
    P = _sym(S + V + R)
    n = P.shape[-1]
    cov = _sym(_solve(P, np.broadcast_to(np.eye(n), P.shape), "belief precision S + V + R"))
    return _mv(cov, s + v + r), cov
