"""The torque-constrained inverse-dynamics QP: build, solve, optimality, failures."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import qpsolvers
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import lsq_linear

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.tracking.controllers import (
    DesiredTrajectory,
    InverseDynamicsPolicy,
    inverse_dynamics_torque,
)
from ocskills.control.tracking.id_qp import (
    ConstrainedInverseDynamicsPolicy,
    IdQpError,
    IdQpProblem,
    InfeasibleIdQpError,
    build_id_qp,
    solve_id_qp,
)
from ocskills.control.validation.execute import execute
from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    ShapeError,
    SolverError,
    UnknownNameError,
)
from ocskills.core.types import FloatArray
from ocskills.robots.catalog import robot_spec
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel


@pytest.fixture(scope="module")
def balancer4() -> SymbolicModel:
    return SymbolicModel.from_spec(robot_spec("balancer4"))


@pytest.fixture(scope="module")
def acrobot() -> SymbolicModel:
    return SymbolicModel.from_spec(robot_spec("acrobot"))


def _random_point(model: SymbolicModel, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    q = rng.uniform(-0.5, 0.5, model.n_q)
    qd = rng.normal(size=model.n_q)
    return model.mass_matrix(q), model.bias(q, qd), rng.normal(scale=3.0, size=model.n_q)


def _check_kkt(problem: IdQpProblem, u: np.ndarray, tol: float) -> None:
    """KKT conditions of min ||A u + d - qdd_des||_W^2 s.t. lb <= u <= ub, checked directly."""
    A, d, W = problem.acc_gain, problem.acc_offset, problem.weight
    grad = 2.0 * A.T @ W @ (A @ u + d - problem.qdd_des)  # gradient of the objective
    lb, ub = problem.lb, problem.ub
    assert lb is not None and ub is not None
    assert np.all(u >= lb) and np.all(u <= ub)  # primal feasibility (exact)
    at_lo = np.isclose(u, lb, rtol=0, atol=1e-12)
    at_hi = np.isclose(u, ub, rtol=0, atol=1e-12)
    free = ~(at_lo | at_hi)
    # stationarity grad + z = 0 with z = 0 on free controls, z = -grad <= 0 at lower bounds
    # (grad >= 0), z >= 0 at upper bounds (grad <= 0): dual feasibility; complementarity holds
    # by construction (z != 0 only at an active bound)
    scale = 1.0 + np.max(np.abs(problem.q))
    assert np.all(np.abs(grad[free]) <= tol * scale)
    assert np.all(grad[at_lo] >= -tol * scale)
    assert np.all(grad[at_hi] <= tol * scale)


def test_equals_plain_inverse_dynamics_without_active_limits(balancer4: SymbolicModel) -> None:
    # eq. (5.1) u = M z + n within 1e-8 relative when the limits are far away
    rng = np.random.default_rng(0)
    for _ in range(5):
        M, n, z = _random_point(balancer4, rng)
        u_id = inverse_dynamics_torque(M, n, z)
        problem = build_id_qp(M, n, z, None, -1e4, 1e4)
        sol = solve_id_qp(problem)
        np.testing.assert_allclose(sol.u, u_id, rtol=1e-8, atol=1e-8 * np.abs(u_id).max())
        np.testing.assert_allclose(sol.qdd, z, atol=1e-8)
        assert sol.active_set == () and sol.refined
        assert sol.objective < 1e-14


def test_kkt_conditions_with_active_limits(balancer4: SymbolicModel) -> None:
    # limits at 40 % of the unconstrained torques: several bounds active; the KKT conditions
    # hold to 1e-9 (relative to max |q|), the stored residuals are at round-off (1e-9), and an
    # independent bounded least-squares solver (scipy BVLS) gives the same torques (1e-8 rel.)
    rng = np.random.default_rng(1)
    for _ in range(5):
        M, n, z = _random_point(balancer4, rng)
        lim = 0.4 * np.abs(inverse_dynamics_torque(M, n, z)) + 0.1
        W = np.diag(rng.uniform(0.5, 2.0, balancer4.n_q))
        problem = build_id_qp(M, n, z, None, -lim, lim, weight=W)
        sol = solve_id_qp(problem)
        assert len(sol.active_set) >= 1
        _check_kkt(problem, sol.u, 1e-9)
        free = np.setdiff1d(np.arange(balancer4.n_q), sol.active_set)
        if free.size:  # the check is not vacuous: a perturbed solution fails it
            worse = sol.u.copy()
            worse[free[0]] += 1e-3 * lim[free[0]]
            with pytest.raises(AssertionError):
                _check_kkt(problem, worse, 1e-9)
        scale = 1.0 + np.max(np.abs(problem.q))
        assert sol.stationarity <= 1e-9 * scale
        assert sol.primal_residual == 0.0 and sol.dual_residual <= 1e-9 * scale
        assert sol.complementarity <= 1e-9 * scale
        # multipliers: negative at lower, positive at upper bounds (qpsolvers' convention)
        assert np.all(sol.multipliers[sol.active_lower] <= 1e-9 * scale)
        assert np.all(sol.multipliers[sol.active_upper] >= -1e-9 * scale)
        Wh = np.sqrt(W)
        ref = lsq_linear(Wh @ problem.acc_gain, Wh @ (z - problem.acc_offset), bounds=(-lim, lim),
                         method="bvls", tol=1e-14)
        np.testing.assert_allclose(sol.u, ref.x, rtol=1e-8, atol=1e-8 * lim.max())
        # no feasible point is better (random feasible samples)
        samples = rng.uniform(-lim, lim, size=(200, balancer4.n_q))
        assert all(problem.objective(s) >= sol.objective - 1e-12 for s in samples)


def test_diagonal_problem_has_the_clipped_closed_form() -> None:
    # M = diag(m), S = I, W = I: the objective separates, u_i = clip(m_i z_i + n_i, lb_i, ub_i)
    # (1e-10 absolute)
    rng = np.random.default_rng(2)
    m = rng.uniform(0.5, 3.0, 5)
    n = rng.normal(size=5)
    z = rng.normal(scale=4.0, size=5)
    lb, ub = -np.array([1.0, 2.0, np.inf, 0.5, 3.0]), np.array([1.0, np.inf, 2.0, 0.5, 3.0])
    sol = solve_id_qp(build_id_qp(np.diag(m), n, z, None, lb, ub))
    np.testing.assert_allclose(sol.u, np.clip(m * z + n, lb, ub), atol=1e-10)
    expected_active = (m * z + n < lb) | (m * z + n > ub)
    np.testing.assert_array_equal(sol.active_lower | sol.active_upper, expected_active)


def test_underactuated_acrobot(acrobot: SymbolicModel) -> None:
    # S = [0, 1]^T: without limits the QP is the least-squares inverse dynamics (1e-8 rel.),
    # with a tight limit the torque sits at the bound and the KKT conditions hold (1e-9)
    rng = np.random.default_rng(3)
    S = acrobot.actuation_matrix
    M, n, z = _random_point(acrobot, rng)
    u_ls = inverse_dynamics_torque(M, n, z, S)
    free = solve_id_qp(build_id_qp(M, n, z, S, -1e4, 1e4))
    np.testing.assert_allclose(free.u, u_ls, rtol=1e-8)
    lim = 0.5 * abs(float(u_ls[0]))
    problem = build_id_qp(M, n, z, S, -lim, lim)
    tight = solve_id_qp(problem)
    assert tight.active_set == (0,)
    assert abs(tight.u[0]) == pytest.approx(lim, abs=0)
    _check_kkt(problem, tight.u, 1e-9)


def test_problem_is_an_inspectable_qpsolvers_problem() -> None:
    # P = 2 A^T W A and q = -2 A^T W (qdd_des - d): the qpsolvers objective plus c^T W c equals
    # ||qdd(u) - qdd_des||_W^2 (1e-12)
    rng = np.random.default_rng(4)
    L = rng.normal(size=(3, 3))
    M = L @ L.T + 3 * np.eye(3)
    n, z = rng.normal(size=3), rng.normal(size=3)
    problem = build_id_qp(M, n, z, None, -2.0, 2.0)
    assert isinstance(problem, qpsolvers.Problem)
    c = z - problem.acc_offset
    u = rng.normal(size=3)
    value = 0.5 * u @ problem.P @ u + problem.q @ u + c @ c
    assert value == pytest.approx(problem.objective(u), rel=1e-12)
    np.testing.assert_allclose(problem.accelerations(u), np.linalg.solve(M, u - n), atol=1e-12)


def test_infeasible_bounds_carry_the_problem() -> None:
    M, n, z = np.eye(2), np.zeros(2), np.ones(2)
    with pytest.raises(InfeasibleIdQpError,
                       match=r"inverse-dynamics QP is infeasible: torque: lower bound 2") as info:
        build_id_qp(M, n, z, None, [-1.0, 2.0], [1.0, 1.0])
    err = info.value
    assert isinstance(err, BoundsError) and isinstance(err, SolverError)
    assert isinstance(err.problem, IdQpProblem) and err.cause == "infeasible_bounds"
    assert err.problem.lb is not None and err.problem.lb[1] == 2.0
    assert "index 1" in str(err)
    with pytest.raises(InfeasibleIdQpError,
                       match=r"inverse-dynamics QP is infeasible: torque bounds must not be NaN"):
        build_id_qp(M, n, z, None, [np.nan, -1.0], 1.0)
    # a problem edited after building is checked again before solving
    problem = build_id_qp(M, n, z, None, -1.0, 1.0)
    problem.ub = np.array([1.0, -3.0])
    with pytest.raises(InfeasibleIdQpError,
                       match=r"inverse-dynamics QP is infeasible: torque: lower bound") as info2:
        solve_id_qp(problem)
    assert info2.value.problem is problem


def test_solver_failures_raise_package_errors() -> None:
    problem = build_id_qp(np.eye(2) * 2.0, np.ones(2), np.ones(2), None, -1.0, 1.0)
    with pytest.raises(IdQpError, match=r"QP solver 'osqp' found no solution of the inverse-"
                                        r"dynamics QP \(status: maximum iterations reached\)"
                       ) as info:
        solve_id_qp(problem, max_iter=1)  # OSQP stops unconverged
    assert info.value.cause == "solver_failed" and info.value.problem is problem
    assert "maximum iterations" in str(info.value)
    with pytest.raises(IdQpError, match="QP solver 'osqp' raised OSQPException") as info2:
        solve_id_qp(problem, eps_abs=-1.0)  # OSQP rejects the settings (OSQPException)
    assert info2.value.cause == "solver_exception" and info2.value.problem is problem
    assert info2.value.__cause__ is not None
    with pytest.raises(UnknownNameError, match=r"unknown QP solver"):
        solve_id_qp(problem, solver="no_such_solver")
    with pytest.raises(ConfigError,
                       match=r"solve_id_qp needs an IdQpProblem from build_id_qp, got Problem"):
        solve_id_qp(qpsolvers.Problem(np.eye(2), np.zeros(2)))  # type: ignore[arg-type]


def test_bad_inputs() -> None:
    with pytest.raises(ShapeError, match=r"n must have shape \(2,\), got shape \(3,\)"):
        build_id_qp(np.eye(2), np.zeros(3), np.zeros(2), None, -1.0, 1.0)
    with pytest.raises(ShapeError, match=r"S must have shape \(2, any\), got shape \(3, 3\)"):
        build_id_qp(np.eye(2), np.zeros(2), np.zeros(2), np.eye(3), -1.0, 1.0)
    with pytest.raises(ShapeError, match=r"u_min must have shape \(2,\), got shape \(3,\)"):
        build_id_qp(np.eye(2), np.zeros(2), np.zeros(2), None, [-1.0, -1.0, -1.0], 1.0)
    with pytest.raises(ConfigError, match=r"mass matrix M must be positive definite"):
        build_id_qp(-np.eye(2), np.zeros(2), np.zeros(2), None, -1.0, 1.0)  # not PD
    with pytest.raises(ConfigError, match=r"mass matrix M must be symmetric"):
        build_id_qp(np.array([[1.0, 0.5], [0.0, 1.0]]), np.zeros(2), np.zeros(2), None, -1, 1)


def test_constrained_policy_respects_limits_and_matches_id() -> None:
    # on the double pendulum: with loose limits the QP policy equals eq. (5.1) (1e-8 rel.),
    # with tight limits every torque lies within them (exactly)
    model = SymbolicModel.from_spec(robot_spec("double_pendulum"))
    dt, T = 0.01, 50
    t = np.arange(T + 1)[:, None] * dt
    y = np.hstack([np.sin(3 * t), 0.5 * np.cos(2 * t)])
    traj = DesiredTrajectory.from_positions(y, dt)
    rng = np.random.default_rng(5)
    loose = ConstrainedInverseDynamicsPolicy(model, traj, 50.0, 10.0, -1e4, 1e4)
    plain = InverseDynamicsPolicy(model, traj, 50.0, 10.0)
    tight = ConstrainedInverseDynamicsPolicy(model, traj, 50.0, 10.0, -2.0, 2.0)
    n_active = 0
    for step in range(0, T, 10):
        x = rng.normal(size=4)
        u_plain = plain.act(x, step)
        np.testing.assert_allclose(loose.act(x, step), u_plain, rtol=1e-8,
                                   atol=1e-8 * np.abs(u_plain).max())
        u = tight.act(x, step)
        assert np.all(np.abs(u) <= 2.0)
        assert tight.last_solution is not None
        n_active += len(tight.last_solution.active_set)
    assert n_active > 0
    with pytest.raises(ConfigError,
                       match=r"feedforward=True needs desired accelerations: build the trajectory"):
        ConstrainedInverseDynamicsPolicy(model, DesiredTrajectory(y, y), 1.0, 1.0, -1.0, 1.0)
    with pytest.raises(UnknownNameError, match=r"unknown QP solver"):
        ConstrainedInverseDynamicsPolicy(model, traj, 1.0, 1.0, -1.0, 1.0, solver="nope")


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    m=arrays(np.float64, 4, elements=st.floats(0.1, 10.0)),
    n=arrays(np.float64, 4, elements=st.floats(-10.0, 10.0)),
    z=arrays(np.float64, 4, elements=st.floats(-20.0, 20.0)),
    lo=arrays(np.float64, 4, elements=st.floats(-15.0, 5.0)),
    width=arrays(np.float64, 4, elements=st.sampled_from([0.0, 0.5, 3.0, 20.0, np.inf])),
)
def test_diagonal_closed_form_property(m: FloatArray, n: FloatArray, z: FloatArray,
                                       lo: FloatArray, width: FloatArray) -> None:
    # any diagonal problem, including fixed (lb = ub) and one-sided bounds: the solution is the
    # clipped unconstrained torque (1e-9 absolute) and the residuals are at round-off (1e-9)
    ub = lo + width
    sol = solve_id_qp(build_id_qp(np.diag(m), n, z, None, lo, ub))
    np.testing.assert_allclose(sol.u, np.clip(m * z + n, lo, ub), atol=1e-9)
    assert sol.refined
    scale = 1.0 + np.max(np.abs(sol.problem.q))
    assert sol.stationarity <= 1e-9 * scale and sol.dual_residual <= 1e-9 * scale


def test_constrained_policy_in_mujoco() -> None:
    # tracking a fast sine with torque limits of 4 Nm on the double pendulum: the QP policy never
    # commands beyond the limits (violation exactly 0), limits are active on part of the run,
    # and model and MuJoCo costs agree (1e-8 relative; same semi-implicit Euler map)
    spec = robot_spec("double_pendulum")
    model = SymbolicModel.from_spec(spec)
    dt, T = 0.01, 100
    t = np.arange(T + 1)[:, None] * dt
    traj = DesiredTrajectory.from_positions(np.hstack([0.8 * np.sin(4 * t), 0.5 * np.sin(6 * t)]),
                                            dt)
    pol = ConstrainedInverseDynamicsPolicy(model, traj, 100.0, 20.0, -4.0, 4.0)
    cost = QuadraticCost(np.diag([1.0, 1.0, 0.1, 0.1]), 0.01 * np.eye(2), T,
                         x_ref=np.hstack([traj.y, traj.yd]))
    rep = execute(pol, model.discrete(dt, "semi_implicit_euler"), cost, np.zeros(4),
                  twin=MujocoTwin.from_spec(spec, dt), u_low=-4.0, u_high=4.0)
    assert rep.commanded_violation == 0.0 and rep.applied_violation == 0.0
    assert np.mean(np.isclose(np.abs(rep.model.controls), 4.0, atol=1e-12, rtol=0)) > 0.05
    assert rep.mujoco_cost == pytest.approx(rep.model_cost, rel=1e-8)


def test_solve_filters_only_the_backend_notices(monkeypatch: pytest.MonkeyPatch) -> None:
    # The backend's two expected notices are filtered; any other warning reaches the caller.
    import warnings

    problem = build_id_qp(np.eye(1), np.zeros(1), [1.0], None, -5.0, 5.0)
    real = qpsolvers.solve_problem

    def noisy(problem: qpsolvers.Problem, solver: str, **options: Any) -> qpsolvers.Solution:
        warnings.warn("OSQP exited with status 'solved inaccurate'", UserWarning, stacklevel=1)
        warnings.warn("The default value of raise_error will change", PendingDeprecationWarning,
                      stacklevel=1)
        warnings.warn("something else went wrong", RuntimeWarning, stacklevel=1)
        return real(problem, solver, **options)

    monkeypatch.setattr(qpsolvers, "solve_problem", noisy)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = solve_id_qp(problem)
    assert [str(w.message) for w in caught] == ["something else went wrong"]
    np.testing.assert_allclose(sol.u, [1.0], atol=1e-9)  # qdd_des = 1 with M = 1, b = 0


def test_build_refuses_reversed_infinite_bounds_and_overflowing_data(
        capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(BoundsError, match=r"u_min must be < \+inf"):
        build_id_qp(np.eye(1), np.zeros(1), [1.0], None, [np.inf], [np.inf])
    with pytest.raises(ConfigError, match="too large to solve in double precision"):
        build_id_qp(np.eye(1), np.zeros(1), [1e300], None, -5.0, 5.0)
    assert capfd.readouterr().out == ""  # nothing reaches the backend, nothing is printed
