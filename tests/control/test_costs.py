"""Costs: derivatives against central finite differences, constructions, errors."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocskills.control.costs.casadi_cost import CasadiCost
from ocskills.control.costs.limit_costs import JointLimitCost, TorqueLimitCost
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.sum_cost import SumCost
from ocskills.control.costs.trajectory_cost import QuadraticModel, TrajectoryCost
from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.types import FloatArray

EPS = 1e-5  # central-difference step


def fd_model(cost: TrajectoryCost, X: FloatArray, U: FloatArray) -> QuadraticModel:
    """Central finite differences of values (gradients) and of quadratize's gradients (Hessians).

    Step t's cost depends on (x_t, u_t) only, so component j is perturbed at all steps at once.
    """
    T, n_x = X.shape[0] - 1, X.shape[1]
    n_u = U.shape[1]
    lx = np.zeros((T + 1, n_x))
    lu = np.zeros((T, n_u))
    lxx = np.zeros((T + 1, n_x, n_x))
    luu = np.zeros((T, n_u, n_u))
    lux = np.zeros((T, n_u, n_x))
    for j in range(n_x):
        dX = np.zeros_like(X)
        dX[:, j] = EPS
        lx[:, j] = (cost.values(X + dX, U) - cost.values(X - dX, U)) / (2 * EPS)
        mp, mm = cost.quadratize(X + dX, U), cost.quadratize(X - dX, U)
        lxx[:, :, j] = (mp.lx - mm.lx) / (2 * EPS)
        lux[:, :, j] = (mp.lu - mm.lu) / (2 * EPS)
    for j in range(n_u):
        dU = np.zeros_like(U)
        dU[:, j] = EPS
        vp, vm = cost.values(X, U + dU), cost.values(X, U - dU)
        lu[:, j] = (vp[:-1] - vm[:-1]) / (2 * EPS)
        assert vp[-1] == vm[-1]  # the final cost does not depend on controls
        mp, mm = cost.quadratize(X, U + dU), cost.quadratize(X, U - dU)
        luu[:, :, j] = (mp.lu - mm.lu) / (2 * EPS)
    return QuadraticModel(cost.values(X, U), lx, lu, lxx, luu, lux)


def assert_model_close(model: QuadraticModel, ref: QuadraticModel, rtol: float) -> None:
    for name in QuadraticModel._fields:
        a, b = np.asarray(getattr(model, name)), np.asarray(getattr(ref, name))
        assert a.shape == b.shape, name
        scale = max(1.0, float(np.abs(b).max()))
        err = float(np.abs(a - b).max()) / scale
        assert err < rtol, f"{name}: relative error {err:.2e} >= {rtol:g}"


# --------------------------------------------------------------------------------------------
# CasadiCost


def _nonlinear_casadi_cost(T: int, rng: np.random.Generator) -> CasadiCost:
    x, u, p = ca.SX.sym("x", 3), ca.SX.sym("u", 2), ca.SX.sym("p", 2)
    stage = (ca.sin(x[0]) * u[0] ** 2 + ca.exp(0.3 * x[1] * u[1]) + p[0] * ca.sumsqr(x - p[1])
             + x[2] * u[0] * u[1] + ca.cos(u[1]))
    final = p[0] * ca.sumsqr(x) + ca.log(1 + x[0] ** 2) * p[1]
    return CasadiCost.from_expressions(x, u, stage, final, T, p=p,
                                       params=rng.uniform(0.5, 2.0, (T + 1, 2)))


def test_casadi_cost_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(0)
    T = 6
    cost = _nonlinear_casadi_cost(T, rng)
    assert isinstance(cost, TrajectoryCost)
    X, U = rng.standard_normal((T + 1, 3)), rng.standard_normal((T, 2))
    model = cost.quadratize(X, U)
    assert_model_close(model, fd_model(cost, X, U), rtol=1e-6)  # 1e-6 relative
    assert np.allclose(model.value, cost.values(X, U), rtol=0, atol=0)
    # the time-indexed parameters are really used per step: p_t = params[t]
    x0, u0 = X[2], U[2]
    p2 = cost.params[2]
    ref = (np.sin(x0[0]) * u0[0] ** 2 + np.exp(0.3 * x0[1] * u0[1])
           + p2[0] * np.sum((x0 - p2[1]) ** 2) + x0[2] * u0[0] * u0[1] + np.cos(u0[1]))
    assert cost.values(X, U)[2] == pytest.approx(ref, rel=1e-12)


def test_casadi_cost_from_mx_functions_equals_sx() -> None:
    rng = np.random.default_rng(1)
    T = 4
    xm, um = ca.MX.sym("x", 2), ca.MX.sym("u", 1)
    stage = ca.Function("stage", [xm, um], [ca.sumsqr(xm) * (1 + um[0] ** 2) + ca.sin(xm[1])])
    final = ca.Function("final", [xm], [10 * ca.sumsqr(xm)])
    c_mx = CasadiCost(stage, final, T)
    xs, us = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    c_sx = CasadiCost.from_expressions(xs, us, ca.sumsqr(xs) * (1 + us[0] ** 2) + ca.sin(xs[1]),
                                       10 * ca.sumsqr(xs), T)
    X, U = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    assert_model_close(c_mx.quadratize(X, U), c_sx.quadratize(X, U), rtol=1e-14)
    assert_model_close(c_mx.quadratize(X, U), fd_model(c_mx, X, U), rtol=1e-6)


def test_casadi_quadratic_equals_quadratic_cost() -> None:
    rng = np.random.default_rng(2)
    T = 5
    Q = np.diag([2.0, 0.5])
    R = np.array([[0.3]])
    xr = np.array([1.0, -0.5])
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    e = x - xr
    cc = CasadiCost.from_expressions(x, u, ca.mtimes([e.T, Q, e]) + ca.mtimes([u.T, R, u]),
                                     ca.mtimes([e.T, Q, e]), T)
    qc = QuadraticCost(Q, R, T, x_ref=xr)
    X, U = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    assert_model_close(cc.quadratize(X, U), qc.quadratize(X, U), rtol=1e-13)
    assert cc.total(X, U) == pytest.approx(qc.total(X, U), rel=1e-13)


def test_casadi_cost_without_final_and_constant_params() -> None:
    x, u, p = ca.SX.sym("x", 1), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    cost = CasadiCost.from_expressions(x, u, p[0] * (x[0] ** 2 + u[0] ** 2), None, 3, p=p,
                                       params=[2.0])
    X, U = np.ones((4, 1)), np.ones((3, 1))
    np.testing.assert_allclose(cost.values(X, U), [4.0, 4.0, 4.0, 0.0], rtol=1e-15)


def test_casadi_cost_bad_input() -> None:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    with pytest.raises(ConfigError, match="pass params"):
        CasadiCost.from_expressions(x, u, p[0] * ca.sumsqr(x), None, 3, p=p)
    with pytest.raises(ConfigError, match="neither cost function takes"):
        CasadiCost.from_expressions(x, u, ca.sumsqr(x), None, 3, params=np.ones((4, 1)))
    with pytest.raises(ShapeError, match="params"):
        CasadiCost.from_expressions(x, u, p[0] * ca.sumsqr(x), None, 3, p=p,
                                    params=np.ones((3, 1)))
    with pytest.raises(ShapeError, match="output"):
        CasadiCost(ca.Function("l", [x, u], [x]), None, 3)
    with pytest.raises(ConfigError, match="inputs"):
        CasadiCost(ca.Function("l", [x], [ca.sumsqr(x)]), None, 3)
    with pytest.raises(ShapeError, match="final cost input x"):
        CasadiCost(ca.Function("l", [x, u], [ca.sumsqr(x)]),
                   ca.Function("lT", [u], [ca.sumsqr(u)]), 3)
    with pytest.raises(ConfigError, match="other than x, u"):
        CasadiCost.from_expressions(x, u, ca.sumsqr(x) + p[0], None, 3)
    with pytest.raises(ConfigError, match="horizon"):
        CasadiCost.from_expressions(x, u, ca.sumsqr(x), None, 0)
    cost = CasadiCost.from_expressions(x, u, ca.sumsqr(x), None, 3)
    with pytest.raises(ShapeError, match="U"):
        cost.values(np.zeros((4, 2)), np.zeros((4, 1)))


# --------------------------------------------------------------------------------------------
# Limit costs


def _away_from(V: np.ndarray, bounds: tuple[np.ndarray, ...], gap: float = 1e-3) -> np.ndarray:
    """Push entries that lie within ``gap`` of a bound away from it (FD needs a smooth piece)."""
    V = V.copy()
    for b in bounds:
        close = np.abs(V - b) < gap
        V[close] += 2 * gap
    return V


def test_torque_limit_cost_zero_inside_quadratic_outside() -> None:
    lo, hi = np.array([-2.0, -1.0]), np.array([2.0, 3.0])
    cost = TorqueLimitCost(lo, hi, weight=[10.0, 5.0], horizon=3, n_x=2)
    X = np.zeros((4, 2))
    inside = np.array([[0.0, 0.0], [1.9, -0.9], [-1.99, 2.99]])
    np.testing.assert_array_equal(cost.values(X, inside), 0.0)
    m = cost.quadratize(X, inside)
    assert np.all(m.lu == 0) and np.all(m.luu == 0)
    for delta in (0.1, 0.2, 0.4):
        U = np.array([[2.0 + delta, 0.0], [0.0, -1.0 - delta], [2.0 + delta, 3.0 + delta]])
        v = cost.values(X, U)
        # exactly w (u - u_max)^2 per violated component (1e-12 relative)
        np.testing.assert_allclose(v, [10 * delta**2, 5 * delta**2, 15 * delta**2, 0.0],
                                   rtol=1e-12)


def test_limit_costs_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(3)
    T, n_x, n_u = 7, 4, 2
    u_lo, u_hi = np.array([-1.0, -0.5]), np.array([1.0, 0.8])
    q_lo, q_hi = np.array([-0.3, -np.inf]), np.array([0.4, 0.2])
    U = _away_from(1.5 * rng.standard_normal((T, n_u)), (u_lo, u_hi))
    X = rng.standard_normal((T + 1, n_x))
    X[:, :2] = _away_from(0.6 * rng.standard_normal((T + 1, 2)), (q_lo, q_hi))
    tc = TorqueLimitCost(u_lo, u_hi, weight=[30.0, 7.0], horizon=T, n_x=n_x)
    jc = JointLimitCost(q_lo, q_hi, weight=12.0, horizon=T, n_x=n_x, n_u=n_u)
    for cost in (tc, jc):
        assert isinstance(cost, TrajectoryCost)
        assert np.any(cost.values(X, U) > 0) and np.any(cost.values(X, U) == 0)  # both sides
        assert_model_close(cost.quadratize(X, U), fd_model(cost, X, U), rtol=1e-6)


def test_limit_model_is_the_local_quadratic_of_eq_8_17() -> None:
    rng = np.random.default_rng(4)
    lo, hi = np.array([-1.0, -1.0, -np.inf]), np.array([1.0, np.inf, 0.5])
    w = np.array([4.0, 2.0, 8.0])
    cost = TorqueLimitCost(lo, hi, weight=w, horizon=5, n_x=1)
    U = _away_from(2 * rng.standard_normal((5, 3)), (lo, hi), gap=0.05)
    lm = cost.limit_model(U)
    assert np.all(np.isfinite(lm.h))  # infinite bounds never give inf * 0
    np.testing.assert_array_equal(lm.H, lm.upper + lm.lower)
    np.testing.assert_array_equal(lm.upper, np.where(U > hi, w, 0.0))
    np.testing.assert_array_equal(lm.lower, np.where(U < lo, w, 0.0))
    # c(u) = u^T H u - 2 h^T u + const, for any u in the same active set
    X = np.zeros((6, 1))

    def quad(V: FloatArray) -> FloatArray:
        return np.sum(lm.H * V**2, axis=1) - 2 * np.sum(lm.h * V, axis=1)

    dU = 0.01 * rng.standard_normal(U.shape)  # stays inside each piece (gap 0.05)
    const = cost.values(X, U)[:-1] - quad(U)
    np.testing.assert_allclose(cost.values(X, U + dU)[:-1] - quad(U + dU), const,
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cost.quadratize(X, U).luu, 2 * lm.H[:, :, None] * np.eye(3))


def test_limit_exactly_at_the_bound_is_inactive() -> None:
    cost = TorqueLimitCost([-1.0], [1.0], weight=100.0, horizon=2, n_x=1)
    X, U = np.zeros((3, 1)), np.array([[1.0], [-1.0]])
    m = cost.quadratize(X, U)
    assert np.all(m.value == 0) and np.all(m.lu == 0) and np.all(m.luu == 0)
    U2 = U + np.array([[1e-9], [-1e-9]])  # just outside: active, Hessian 2 w
    np.testing.assert_allclose(cost.quadratize(X, U2).luu[:, 0, 0], 200.0)


def test_joint_limit_model_in_state_space() -> None:
    cost = JointLimitCost([-0.5], [0.5], weight=3.0, horizon=2, n_x=4, n_u=1, indices=[2])
    X = np.zeros((3, 4))
    X[1, 2] = 0.7
    X[2, 2] = -0.9
    X[:, 0] = 5.0  # not limited
    lm = cost.limit_model(X)
    np.testing.assert_array_equal(lm.H[:, [0, 1, 3]], 0.0)
    np.testing.assert_allclose(lm.h[:, 2], [0.0, 3.0 * 0.5, 3.0 * -0.5])
    np.testing.assert_allclose(cost.values(X, np.zeros((2, 1))), [0.0, 3 * 0.04, 3 * 0.16])


def test_limit_costs_bad_input() -> None:
    with pytest.raises(BoundsError, match="lower bound"):
        TorqueLimitCost([1.0], [0.0], weight=1.0, horizon=3, n_x=1)
    with pytest.raises(BoundsError, match="NaN"):
        TorqueLimitCost([np.nan], [0.0], weight=1.0, horizon=3, n_x=1)
    with pytest.raises(ConfigError, match="weight must be > 0"):
        TorqueLimitCost([-1.0], [1.0], weight=0.0, horizon=3, n_x=1)
    with pytest.raises(ShapeError, match="weight"):
        TorqueLimitCost([-1.0, -1.0], [1.0, 1.0], weight=[1.0, 2.0, 3.0], horizon=3, n_x=1)
    with pytest.raises(ConfigError, match="indices"):
        JointLimitCost([-1.0], [1.0], weight=1.0, horizon=3, n_x=2, n_u=1, indices=[2])
    with pytest.raises(ConfigError, match="horizon"):
        JointLimitCost([-1.0], [1.0], weight=1.0, horizon=0, n_x=2, n_u=1)
    cost = TorqueLimitCost([-1.0], [1.0], weight=1.0, horizon=3, n_x=1)
    with pytest.raises(ShapeError, match="U"):
        cost.values(np.zeros((4, 1)), np.zeros((3, 2)))


# --------------------------------------------------------------------------------------------
# SumCost


def test_sum_cost_adds_values_and_models() -> None:
    rng = np.random.default_rng(5)
    T = 6
    a = QuadraticCost(np.eye(2), [[0.1]], T)
    b = TorqueLimitCost([-0.5], [0.5], weight=20.0, horizon=T, n_x=2)
    c = JointLimitCost([-0.2], [0.2], weight=5.0, horizon=T, n_x=2, n_u=1)
    s = SumCost(a, b, c)
    assert isinstance(s, TrajectoryCost) and s.horizon == T
    X, U = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    np.testing.assert_allclose(s.values(X, U), a.values(X, U) + b.values(X, U) + c.values(X, U))
    ms = s.quadratize(X, U)
    for name in QuadraticModel._fields:
        ref = sum(np.asarray(getattr(m.quadratize(X, U), name)) for m in (a, b, c))
        np.testing.assert_allclose(getattr(ms, name), ref, rtol=1e-15)
    with pytest.raises(ConfigError, match="same horizon"):
        SumCost(a, QuadraticCost(np.eye(2), [[0.1]], T + 1))
    with pytest.raises(ConfigError, match="at least one"):
        SumCost()
    with pytest.raises(ConfigError, match="not a TrajectoryCost"):
        SumCost(a, object())  # type: ignore[arg-type]
    with pytest.raises(ShapeError,
                       match=r"X must have shape \(7, 3\), got"):  # n_x mismatch between terms
        SumCost(a, QuadraticCost(np.eye(3), [[0.1]], T)).quadratize(X, U)
