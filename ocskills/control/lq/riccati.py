r"""Finite-horizon time-varying LQR with affine dynamics: the reference every planner is tested on.

Problem (``t = 0 .. T-1``, states ``x_t`` (n_x), controls ``u_t`` (n_u)):

.. math::

    x_{t+1} = A_t x_t + B_t u_t + c_t (+ w_t), \qquad
    J = \sum_{t=0}^{T-1} l_t(x_t, u_t) + l_T(x_T),

where every ``l_t`` is the quadratic of a
:class:`~ocskills.control.costs.trajectory_cost.QuadraticModel`
taken around a nominal trajectory ``(\bar x_t, \bar u_t)`` (``dx = x - \bar x``,
``du = u - \bar u``):

.. math:: l_t = v_t + l_x^T dx + l_u^T du + \tfrac12 dx^T l_{xx} dx
          + \tfrac12 du^T l_{uu} du + du^T l_{ux} dx .

With a zero nominal the model *is* the cost in absolute coordinates; :func:`lq_model` builds
one from weights in the thesis' convention ``x^T Q x + u^T R u + 2 u^T N x + q^T x + r^T u``.

The solver first rewrites every stage in absolute coordinates,
``l_t = \tfrac12 x^T L_{xx} x + \tfrac12 u^T L_{uu} u + u^T L_{ux} x + g_x^T x + g_u^T u + g_0``,
then runs the backward Riccati recursion for the value function
``V_t(x) = \tfrac12 x^T P_t x + p_t^T x + s_t`` from ``P_T = L_{xx,T}, p_T = g_{x,T},
s_T = g_{0,T}``:

.. math::

    Q_{xx} &= L_{xx} + A^T P' A, \quad Q_{uu} = L_{uu} + B^T P' B, \quad
    Q_{ux} = L_{ux} + B^T P' A, \\
    q_x &= g_x + A^T (P' c + p'), \quad q_u = g_u + B^T (P' c + p'), \quad
    q_0 = g_0 + s' + p'^T c + \tfrac12 c^T P' c, \\
    K_t &= -Q_{uu}^{-1} Q_{ux}, \quad k_t = -Q_{uu}^{-1} q_u, \\
    P_t &= Q_{xx} + Q_{ux}^T K_t, \quad p_t = q_x + Q_{ux}^T k_t, \quad
    s_t = q_0 + \tfrac12 q_u^T k_t

(primes denote step ``t + 1``). The optimal law is ``u_t = k_t + K_t x_t``, the optimal cost
``J^*(x_0) = \tfrac12 x_0^T P_0 x_0 + p_0^T x_0 + s_0``. Under additive process noise
``w_t ~ N(0, W_t)`` (and ``x_0 ~ N(\mu_0, \Sigma_0)``) the same law is optimal (certainty
equivalence) and its expected cost is

.. math:: E[J] = J^*(\mu_0) + \tfrac12 \operatorname{tr}(P_0 \Sigma_0)
          + \tfrac12 \sum_{t=0}^{T-1} \operatorname{tr}(P_{t+1} W_t),

i.e. ``J^* + \sum_t tr(\tilde P_{t+1} W_t)`` with ``\tilde P = P / 2`` the value-function
matrix in the thesis' no-1/2 convention ``V = x^T \tilde P x``. Noise on the applied controls
is covered too (:func:`expected_cost`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.aico.batched_linalg import sym as _sym
from ocskills.control.costs.lq_model import absolute_terms, lq_model, model_values, nominal_or_zero
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linearize import Linearization
from ocskills.control.lq.info import RiccatiInfo
from ocskills.control.plan import Plan
from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.shapes import check_array, per_step_matrices
from ocskills.core.types import FloatArray

__all__ = [
    "RiccatiSolution",
    "absolute_terms",
    "expected_cost",
    "forward_pass",
    "lq_model",
    "model_values",
    "riccati_backward",
    "solve_lq",
    "solve_tvlqr",
]


class RiccatiSolution(NamedTuple):
    """Output of :func:`riccati_backward`.

    Attributes
    ----------
    K : ndarray, shape (T, n_u, n_x)
        Feedback gains of ``u_t = k_t + K_t x_t``.
    k : ndarray, shape (T, n_u)
        Affine terms.
    P : ndarray, shape (T + 1, n_x, n_x)
        Value-function Hessians, ``V_t(x) = 1/2 x^T P_t x + p_t^T x + s_t``.
    p : ndarray, shape (T + 1, n_x)
        Value-function gradients at ``x = 0``.
    s : ndarray, shape (T + 1,)
        Value-function constants.
    """

    K: FloatArray
    k: FloatArray
    P: FloatArray
    p: FloatArray
    s: FloatArray

    def value(self, x: ArrayLike, t: int = 0) -> float:
        """Optimal cost-to-go ``V_t(x)``."""
        xv = check_array("x", x, (self.P.shape[1],))
        return float(0.5 * xv @ self.P[t] @ xv + self.p[t] @ xv + self.s[t])


def _check_problem(
    A: ArrayLike, B: ArrayLike, c: ArrayLike | None, model: QuadraticModel
) -> tuple[FloatArray, FloatArray, FloatArray, QuadraticModel]:
    Aa = check_array("A", A, ndim=3)
    T, n_x = Aa.shape[0], Aa.shape[1]
    if T < 1:
        raise ConfigError("the horizon T (A.shape[0]) must be at least 1")
    Aa = check_array("A", Aa, (T, n_x, n_x))
    Ba = check_array("B", B, (T, n_x, None))
    n_u = Ba.shape[2]
    ca_ = np.zeros((T, n_x)) if c is None else check_array("c", c, (T, n_x))
    checked = QuadraticModel(
        value=check_array("model.value", model.value, (T + 1,)),
        lx=check_array("model.lx", model.lx, (T + 1, n_x)),
        lu=check_array("model.lu", model.lu, (T, n_u)),
        lxx=_sym(check_array("model.lxx", model.lxx, (T + 1, n_x, n_x))),
        luu=_sym(check_array("model.luu", model.luu, (T, n_u, n_u))),
        lux=check_array("model.lux", model.lux, (T, n_u, n_x)),
    )
    return Aa, Ba, ca_, checked


def riccati_backward(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    model: QuadraticModel,
    X_nom: ArrayLike | None = None,
    U_nom: ArrayLike | None = None,
) -> RiccatiSolution:
    """Backward Riccati recursion with affine terms (equations in the module docstring).

    Parameters
    ----------
    A : array_like, shape (T, n_x, n_x)
    B : array_like, shape (T, n_x, n_u)
    c : array_like, shape (T, n_x), or None
        Affine dynamics term (``None``: zero).
    model : QuadraticModel
        Quadratic stage and final costs around ``(X_nom, U_nom)``.
    X_nom : array_like, shape (T + 1, n_x), optional
        Nominal states of the model (default zero: the model holds absolute weights).
    U_nom : array_like, shape (T, n_u), optional
        Nominal controls of the model (default zero).

    Returns
    -------
    RiccatiSolution

    Raises
    ------
    ShapeError
        Inconsistent shapes.
    SolverError
        ``Q_uu`` is not positive definite at some step (the message names the step).
    """
    Aa, Ba, ca_, m = _check_problem(A, B, c, model)
    T, n_x, n_u = Aa.shape[0], Aa.shape[1], Ba.shape[2]
    Xn = nominal_or_zero("X_nom", X_nom, (T + 1, n_x))
    Un = nominal_or_zero("U_nom", U_nom, (T, n_u))
    gx, gu, g0 = absolute_terms(m, Xn, Un)
    K = np.zeros((T, n_u, n_x))
    k = np.zeros((T, n_u))
    P = np.zeros((T + 1, n_x, n_x))
    p = np.zeros((T + 1, n_x))
    s = np.zeros(T + 1)
    P[T] = m.lxx[T]
    p[T], s[T] = gx[T], g0[T]
    for t in range(T - 1, -1, -1):
        At, Bt, ct, Pn, pn = Aa[t], Ba[t], ca_[t], P[t + 1], p[t + 1]
        PA, PB = Pn @ At, Pn @ Bt
        lin = Pn @ ct + pn
        Qxx = m.lxx[t] + At.T @ PA
        Quu = m.luu[t] + Bt.T @ PB
        Qux = m.lux[t] + Bt.T @ PA
        qx = gx[t] + At.T @ lin
        qu = gu[t] + Bt.T @ lin
        q0 = g0[t] + s[t + 1] + pn @ ct + 0.5 * ct @ Pn @ ct
        Quu = 0.5 * (Quu + Quu.T)
        try:
            L = np.linalg.cholesky(Quu)
        except np.linalg.LinAlgError as exc:
            eig = np.linalg.eigvalsh(Quu).min()
            raise SolverError(
                f"Riccati backward pass: Q_uu at step t={t} is not positive definite "
                f"(smallest eigenvalue {eig:.3g}); l_uu + B^T P B must be positive definite "
                "at every step"
            ) from exc
        sol = np.linalg.solve(L.T, np.linalg.solve(L, np.column_stack([Qux, qu])))
        K[t], k[t] = -sol[:, :n_x], -sol[:, n_x]
        Pt = Qxx + Qux.T @ K[t]
        P[t] = 0.5 * (Pt + Pt.T)
        p[t] = qx + Qux.T @ k[t]
        s[t] = q0 + 0.5 * qu @ k[t]
    return RiccatiSolution(K, k, P, p, s)


def forward_pass(
    A: ArrayLike, B: ArrayLike, c: ArrayLike | None, K: FloatArray, k: FloatArray, x0: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Roll out ``u_t = k_t + K_t x_t``, ``x_{t+1} = A_t x_t + B_t u_t + c_t``.

    Returns
    -------
    X : ndarray, shape (T + 1, n_x)
    U : ndarray, shape (T, n_u)
    """
    Aa = np.asarray(A, dtype=np.float64)
    Ba = np.asarray(B, dtype=np.float64)
    T, n_x = Aa.shape[0], Aa.shape[1]
    ca_ = np.zeros((T, n_x)) if c is None else np.asarray(c, dtype=np.float64)
    X = np.zeros((T + 1, n_x))
    U = np.zeros((T, Ba.shape[2]))
    X[0] = check_array("x0", x0, (n_x,))
    for t in range(T):
        U[t] = k[t] + K[t] @ X[t]
        X[t + 1] = Aa[t] @ X[t] + Ba[t] @ U[t] + ca_[t]
    return X, U


def expected_cost(
    solution: RiccatiSolution,
    x0: ArrayLike,
    W: ArrayLike | None = None,
    x0_cov: ArrayLike | None = None,
    *,
    control_cov: ArrayLike | None = None,
    B: ArrayLike | None = None,
    luu: ArrayLike | None = None,
) -> float:
    r"""Expected cost of the optimal law under additive Gaussian noise.

    Process noise ``w_t ~ N(0, W_t)`` in ``x_{t+1} = A_t x_t + B_t u_t + c_t + w_t``, an
    uncertain initial state ``x_0 ~ N(\mu_0, \Sigma_0)``, and noise on the applied control
    ``u_t + \epsilon_t``, ``\epsilon_t ~ N(0, \Sigma_{u,t})`` (the cost is charged on the
    applied control, as in the via-point task of ch. 8.3.1):

    .. math:: E[J] = V_0(\mu_0) + \tfrac12 tr(P_0 \Sigma_0)
              + \tfrac12 \sum_{t=0}^{T-1} \big[tr(P_{t+1} (W_t + B_t \Sigma_{u,t} B_t^T))
              + tr(l_{uu,t} \Sigma_{u,t})\big]

    (the noise is independent of the state, so the certainty-equivalent law stays optimal).

    Parameters
    ----------
    solution : RiccatiSolution
    x0 : array_like, shape (n_x,)
        Initial state (mean ``mu_0``).
    W : array_like, shape (n_x, n_x) or (T, n_x, n_x), optional
        Process-noise covariance (default 0).
    x0_cov : array_like, shape (n_x, n_x), optional
        Covariance ``Sigma_0`` of the initial state (default 0).
    control_cov : array_like, shape (n_u, n_u) or (T, n_u, n_u), optional
        Covariance of the control noise; needs ``B`` (T, n_x, n_u) and the model's ``luu``
        (T, n_u, n_u).

    Raises
    ------
    ConfigError
        ``control_cov`` without ``B`` and ``luu``.
    """
    T, n_u, n_x = solution.K.shape
    out = solution.value(x0, 0)
    if W is not None:
        Wa = per_step_matrices("W", W, T, n_x)
        out += 0.5 * float(np.einsum("tij,tji->", solution.P[1:], Wa))
    if x0_cov is not None:
        S0 = check_array("x0_cov", x0_cov, (n_x, n_x))
        out += 0.5 * float(np.trace(solution.P[0] @ S0))
    if control_cov is not None:
        if B is None or luu is None:
            raise ConfigError("control_cov needs the dynamics' B and the model's luu")
        Su = per_step_matrices("control_cov", control_cov, T, n_u)
        Ba = check_array("B", B, (T, n_x, n_u))
        La = check_array("luu", luu, (T, n_u, n_u))
        BtPB = np.einsum("tia,tij,tjb->tab", Ba, solution.P[1:], Ba)
        out += 0.5 * float(np.einsum("tab,tba->", BtPB + La, Su))
    return out


def solve_tvlqr(
    A: ArrayLike,
    B: ArrayLike,
    c: ArrayLike | None,
    model: QuadraticModel,
    x0: ArrayLike,
    X_nom: ArrayLike | None = None,
    U_nom: ArrayLike | None = None,
    W: ArrayLike | None = None,
    control_cov: ArrayLike | None = None,
) -> Plan[RiccatiInfo]:
    """Solve the finite-horizon LQ problem: backward recursion, then forward pass.

    Parameters
    ----------
    A, B, c, model, X_nom, U_nom
        As in :func:`riccati_backward`.
    x0 : array_like, shape (n_x,)
        Initial state.
    W : array_like, shape (n_x, n_x) or (T, n_x, n_x), optional
        Process-noise covariance.
    control_cov : array_like, shape (n_u, n_u) or (T, n_u, n_u), optional
        Covariance of additive noise on the applied controls. If ``W`` or ``control_cov`` is
        given, ``plan.info.expected_cost`` holds :func:`expected_cost`.

    Returns
    -------
    Plan[RiccatiInfo]
        ``x, u`` the optimal noise-free trajectory, ``K, k`` the optimal law, ``cost`` the
        model's value along it; ``info`` holds ``P, p, s`` (value function),
        ``optimal_cost`` (``V_0(x_0)``, equal to ``cost`` up to round-off) and possibly
        ``expected_cost``. Controls are unbounded (``u_low = -inf``, ``u_high = inf``).
    """
    sol = riccati_backward(A, B, c, model, X_nom, U_nom)
    X, U = forward_pass(A, B, c, sol.K, sol.k, x0)
    cost = float(np.sum(model_values(model, X, U, X_nom, U_nom)))
    n_u = U.shape[1]
    expected = None
    if W is not None or control_cov is not None:
        expected = expected_cost(
            sol, x0, W, control_cov=control_cov, B=B, luu=_sym(np.asarray(model.luu, float))
        )
    info = RiccatiInfo(stop_reason="solved", expected_cost=expected, P=sol.P, p=sol.p, s=sol.s,
                       optimal_cost=sol.value(x0))
    return Plan(
        x=X,
        u=U,
        K=sol.K,
        k=sol.k,
        cost=cost,
        cost_history=(cost,),
        converged=True,
        iterations=1,
        u_low=np.full(n_u, -np.inf),
        u_high=np.full(n_u, np.inf),
        info=info,
    )


def solve_lq(
    dynamics_linearization: Linearization | tuple[Any, ...],
    quadratic_model: QuadraticModel,
    x0: ArrayLike,
    X_nom: ArrayLike | None = None,
    U_nom: ArrayLike | None = None,
    W: ArrayLike | None = None,
    control_cov: ArrayLike | None = None,
) -> Plan[RiccatiInfo]:
    """:func:`solve_tvlqr` taking ``(A, B)`` or ``(A, B, c)``.

    ``dynamics_linearization`` is typically the
    :class:`~ocskills.control.dynamics.linearize.Linearization` of
    :func:`~ocskills.control.dynamics.linearize.linearize_trajectory` at ``(X_nom, U_nom)``; its
    ``c`` is
    the affine term in absolute coordinates. The model is expanded around ``(X_nom, U_nom)``
    (default zero).
    """
    parts = tuple(dynamics_linearization)
    if len(parts) not in (2, 3):
        raise ConfigError(
            f"dynamics_linearization must be (A, B) or (A, B, c), got {len(parts)} entries"
        )
    c = parts[2] if len(parts) == 3 else None
    return solve_tvlqr(
        parts[0], parts[1], c, quadratic_model, x0, X_nom, U_nom, W, control_cov
    )
