"""Tests of iLQG with box limits: LQ optimality (Riccati, dense QP), noise model, bad input."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from ilqg_lq_problems import AffineDynamics, random_lq_problem
from numpy.typing import ArrayLike
from qpsolvers import solve_qp
from scipy import sparse

from ocskills.control import OptimalControlProblem, solve
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.backward import NoiseModel, backward_pass
from ocskills.control.ilqg.driver import ILQGOptions, ilqg, line_search_batches
from ocskills.control.lq.riccati import expected_cost, riccati_backward, solve_lq
from ocskills.core.exceptions import BoundsError, ConfigError, DivergenceError, ShapeError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel

LQ_CASES = [(0, 4, 2, False), (1, 4, 2, True), (2, 3, 1, True), (3, 6, 3, False), (4, 5, 2, True)]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _riccati_reference(dyn: AffineDynamics, cost: QuadraticCost, x0: np.ndarray) -> Any:
    T = cost.horizon
    X0, U0 = np.zeros((T + 1, dyn.n_x)), np.zeros((T, dyn.n_u))
    return solve_lq(linearize_trajectory(dyn, X0, U0), cost.quadratize(X0, U0), x0, X0, U0)


@pytest.mark.parametrize(("seed", "n_x", "n_u", "unstable"), LQ_CASES)
@pytest.mark.parametrize("reg_type", ["control", "state"])
def test_lq_problem_matches_riccati(seed: int, n_x: int, n_u: int, unstable: bool,
                                    reg_type: str) -> None:
    dyn, cost, x0 = random_lq_problem(seed, n_x, n_u, T=20, unstable=unstable)
    ref = _riccati_reference(dyn, cost, x0)
    U0 = np.random.default_rng(seed).standard_normal((20, n_u))
    plan = ilqg(dyn, cost, x0, U0, options=ILQGOptions(reg_type=reg_type))
    assert plan.converged and plan.iterations <= 2  # Newton's method on a quadratic
    tol = 1e-6  # relative, as asked by the issue
    assert _rel(plan.K, ref.K) < tol
    assert _rel(plan.k, ref.k) < tol
    assert _rel(plan.x, ref.x) < tol and _rel(plan.u, ref.u) < tol
    assert abs(plan.cost - ref.cost) < tol * abs(ref.cost)
    # the plan's law reproduces its own trajectory: u_t = k_t + K_t x_t
    np.testing.assert_allclose(plan.k + np.einsum("tux,tx->tu", plan.K, plan.x[:-1]), plan.u,
                               atol=1e-10)  # 1e-10 absolute
    assert len(plan.cost_history) == plan.iterations + 1
    assert plan.cost_history[-1] == plan.cost
    # every phase ran: one expansion and backward pass per iteration plus the final one
    assert all(n >= plan.iterations for n in plan.info.calls)
    assert all(seconds > 0 for seconds in plan.info.timings)


def test_parallel_line_search_gives_same_plan() -> None:
    dyn, cost, x0 = random_lq_problem(7, unstable=True)
    lo, hi = np.array([-0.5, -0.5]), np.array([0.5, 0.5])
    serial = ilqg(dyn, cost, x0, np.zeros((20, 2)), lo, hi,
                  options=ILQGOptions(parallel_line_search=False))
    par = ilqg(dyn, cost, x0, np.zeros((20, 2)), lo, hi,
               options=ILQGOptions(parallel_line_search=True))
    assert serial.info.calls.forward >= par.info.calls.forward
    np.testing.assert_allclose(par.u, serial.u, atol=1e-9)  # same iterates up to round-off


def test_backward_pass_alone_is_the_exact_newton_step() -> None:
    """On an LQ problem one backward pass at any nominal gives the optimum's gains and change."""
    dyn, cost, x0 = random_lq_problem(5, unstable=True)
    T = cost.horizon
    rng = np.random.default_rng(5)
    U = rng.standard_normal((T, 2))
    X = np.empty((T + 1, 4))
    X[0] = x0
    for t in range(T):
        X[t + 1] = dyn.step(X[t], U[t])
    A, B, _ = linearize_trajectory(dyn, X, U)
    bp = backward_pass(A, B, cost.quadratize(X, U), U)
    ref = _riccati_reference(dyn, cost, x0)
    assert bp.failed_step is None and np.all(bp.free)
    assert _rel(bp.K, ref.K) < 1e-9  # gains do not depend on the nominal (1e-9 relative)
    # expected improvement of the full step equals the true one (quadratic problem)
    assert abs(-(bp.dV[0] + bp.dV[1]) - (cost.total(X, U) - ref.cost)) < 1e-8 * ref.cost
    # Riccati value Hessians: V_xx (1/2 convention) equals P of the reference
    np.testing.assert_allclose(bp.Vxx, ref.info.P, rtol=1e-9, atol=1e-9)


def test_backward_pass_regularization_and_failure() -> None:
    dyn, cost, x0 = random_lq_problem(6)
    T = cost.horizon
    X, U = np.zeros((T + 1, 4)), np.zeros((T, 2))
    A, B, _ = linearize_trajectory(dyn, X, U)
    model = cost.quadratize(X, U)
    big = 1e8
    bp = backward_pass(A, B, model, U, mu=big)
    # huge control regularization: k -> -Q_u / mu (a gradient step), 1e-6 relative
    Qu_last = model.lu[T - 1] + B[T - 1].T @ model.lx[T]
    np.testing.assert_allclose(bp.k[T - 1], -Qu_last / big, rtol=1e-6)
    bad = model._replace(luu=-1e3 * np.broadcast_to(np.eye(2), (T, 2, 2)))
    fail = backward_pass(A, B, bad, U)
    assert fail.failed_step == T - 1
    fail_box = backward_pass(A, B, bad, U, -np.ones(2), np.ones(2))
    assert fail_box.failed_step == T - 1
    with pytest.raises(ConfigError, match=r"regularization mu must be finite and >= 0, got -1\.0"):
        backward_pass(A, B, model, U, mu=-1.0)
    with pytest.raises(ConfigError, match=r"reg_type must be one of"):
        backward_pass(A, B, model, U, reg_type="levenberg")


def _dense_box_qp_solution(dyn: AffineDynamics, cost: QuadraticCost, x0: np.ndarray,
                           lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Optimal controls of the whole constrained LQ problem as one dense QP (OSQP)."""
    T, n_x, n_u = cost.horizon, dyn.n_x, dyn.n_u
    Phi = np.zeros((T + 1, n_x, n_x))
    G = np.zeros((T + 1, n_x, T, n_u))
    off = np.zeros((T + 1, n_x))
    Phi[0] = np.eye(n_x)
    for t in range(T):
        Phi[t + 1] = dyn.A @ Phi[t]
        G[t + 1] = np.einsum("ij,jsu->isu", dyn.A, G[t])
        G[t + 1, :, t] = dyn.B
        off[t + 1] = dyn.A @ off[t] + dyn.c
    Gm = G.reshape((T + 1) * n_x, T * n_u)
    Qb = sparse.block_diag(list(cost.Q)).toarray()
    Rb = sparse.block_diag(list(cost.R)).toarray()
    free_x = (np.einsum("tij,j->ti", Phi, x0) + off - cost.x_ref).reshape(-1)
    H = 2.0 * (Gm.T @ Qb @ Gm + Rb)
    g = 2.0 * Gm.T @ Qb @ free_x - 2.0 * Rb @ cost.u_ref.reshape(-1)
    u = solve_qp(sparse.csc_matrix(H), g, lb=np.tile(lo, T), ub=np.tile(hi, T), solver="osqp",
                 eps_abs=1e-12, eps_rel=1e-12, max_iter=400000, polishing=True,
                 raise_error=False)
    assert u is not None
    return np.asarray(u).reshape(T, n_u)


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_box_limits_constrained_optimum_and_policy_within_limits(seed: int) -> None:
    dyn, cost, x0 = random_lq_problem(seed, unstable=True)
    x0 = 3.0 * x0
    lo, hi = np.array([-0.5, -0.3]), np.array([0.4, 0.6])
    U_ref = _dense_box_qp_solution(dyn, cost, x0, lo, hi)
    active = (U_ref <= lo + 1e-7) | (U_ref >= hi - 1e-7)
    assert active.mean() > 0.2  # the limits matter in this problem
    plan = ilqg(dyn, cost, x0, np.zeros((20, 2)), lo, hi,
                options=ILQGOptions(tol_fun=1e-13, tol_grad=1e-10))
    assert plan.converged
    np.testing.assert_allclose(plan.u, U_ref, atol=1e-5)  # 1e-5 against the dense QP
    # the unclipped law k + K x already respects the limits along the plan
    law = plan.k + np.einsum("tux,tx->tu", plan.K, plan.x[:-1])
    np.testing.assert_allclose(law, plan.u, atol=1e-10)
    assert np.all(law >= lo - 1e-12) and np.all(law <= hi + 1e-12)
    # clamped controls get zero feedback
    free = plan.info.free
    assert free is not None  # a box-limited plan records its free set
    assert np.all(plan.K[~free] == 0.0) and np.any(~free)
    # executing the policy from perturbed states never commands a control outside the limits
    policy = plan.policy()
    rng = np.random.default_rng(seed)
    for _ in range(5):
        x = x0 + rng.standard_normal(4)
        for t in range(cost.horizon):
            u = policy.act(x, t)
            assert np.all(u >= lo) and np.all(u <= hi)
            x = dyn.step(x, u)


def _moment_expected_cost(dyn: AffineDynamics, cost: QuadraticCost, x0: np.ndarray,
                          K: np.ndarray, k: np.ndarray, W: np.ndarray,
                          sig_m: np.ndarray) -> float:
    """Exact expected cost of u = k + K x under additive W and multiplicative noise."""
    m, S, total = x0.copy(), np.zeros((4, 4)), 0.0
    for t in range(cost.horizon):
        dx = m - cost.x_ref[t]
        ub = k[t] + K[t] @ m
        du = ub - cost.u_ref[t]
        total += dx @ cost.Q[t] @ dx + np.trace(cost.Q[t] @ S)
        total += du @ cost.R[t] @ du + np.trace(cost.R[t] @ K[t] @ S @ K[t].T)
        Euu = np.outer(ub, ub) + K[t] @ S @ K[t].T
        Acl = dyn.A + dyn.B @ K[t]
        S = Acl @ S @ Acl.T + W + dyn.B @ np.diag(sig_m**2 * np.diag(Euu)) @ dyn.B.T
        m = dyn.A @ m + dyn.B @ ub + dyn.c
    dx = m - cost.x_ref[-1]
    return float(total + dx @ cost.Q[-1] @ dx + np.trace(cost.Q[-1] @ S))


def test_additive_noise_changes_only_the_expected_cost() -> None:
    dyn, cost, x0 = random_lq_problem(20, unstable=True)
    W = 0.01 * np.eye(4)
    sig_a = np.array([0.2, 0.1])
    plan = ilqg(dyn, cost, x0, np.zeros((20, 2)), noise=NoiseModel(W, control_std=sig_a))
    ref = _riccati_reference(dyn, cost, x0)
    assert _rel(plan.K, ref.K) < 1e-6 and _rel(plan.u, ref.u) < 1e-6  # certainty equivalence
    W_tot = W + dyn.B @ np.diag(sig_a**2) @ dyn.B.T
    T = cost.horizon
    X0, U0 = np.zeros((T + 1, 4)), np.zeros((T, 2))
    sol = riccati_backward(*linearize_trajectory(dyn, X0, U0), cost.quadratize(X0, U0), X0, U0)
    expected = expected_cost(sol, x0, W_tot)
    assert plan.info.expected_cost is not None  # planned under noise
    assert abs(plan.info.expected_cost - expected) < 1e-6 * expected  # 1e-6 relative


def test_multiplicative_noise_law_is_optimal_for_the_expected_cost() -> None:
    dyn, cost, x0 = random_lq_problem(21, unstable=True)
    x0 = 3.0 * x0
    W = 0.001 * np.eye(4)
    sig_m = np.array([0.5, 0.8])
    plan = ilqg(dyn, cost, x0, np.zeros((20, 2)), noise=NoiseModel(
        W, control_multiplicative_std=sig_m), options=ILQGOptions(tol_fun=1e-12))
    assert plan.converged
    exact = _moment_expected_cost(dyn, cost, x0, plan.K, plan.k, W, sig_m)
    assert plan.info.expected_cost is not None  # planned under noise
    assert abs(plan.info.expected_cost - exact) < 1e-6 * exact  # prediction, 1e-6 relative
    det = _riccati_reference(dyn, cost, x0)
    det_cost = _moment_expected_cost(dyn, cost, x0, det.K, det.k, W, sig_m)
    assert exact < det_cost * (1 - 1e-3)  # the noise-aware law is better under this noise
    rng = np.random.default_rng(0)
    for _ in range(5):  # local optimality of (K, k) for the exact expected cost
        dK, dk = rng.standard_normal(plan.K.shape), rng.standard_normal(plan.k.shape)
        for eps in (1e-3, -1e-3):
            pert = _moment_expected_cost(dyn, cost, x0, plan.K + eps * dK, plan.k + eps * dk,
                                         W, sig_m)
            assert pert > exact


class _NaNCost:
    """QuadraticCost whose derivatives become NaN after ``calls`` quadratizations."""

    def __init__(self, base: QuadraticCost, calls: int) -> None:
        self.base, self.calls = base, calls

    @property
    def horizon(self) -> int:
        return self.base.horizon

    def values(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        return self.base.values(X, U)

    def total(self, X: np.ndarray, U: np.ndarray) -> float:
        return self.base.total(X, U)

    def quadratize(self, X: np.ndarray, U: np.ndarray) -> QuadraticModel:
        self.calls -= 1
        model = self.base.quadratize(X, U)
        return model._replace(lx=model.lx * np.nan) if self.calls < 0 else model


class _ConcaveCost(_NaNCost):
    def quadratize(self, X: np.ndarray, U: np.ndarray) -> QuadraticModel:
        model = self.base.quadratize(X, U)
        return model._replace(luu=-1e14 * np.broadcast_to(np.eye(2), model.luu.shape))


def test_divergence_and_regularization_overflow() -> None:
    dyn, cost, x0 = random_lq_problem(30)
    U0 = np.zeros((20, 2))
    # derivatives at the trajectory accepted in iteration 1 are needed by iteration 2
    with pytest.raises(DivergenceError, match="iteration 2"):
        ilqg(dyn, _NaNCost(cost, calls=1), x0, U0)
    blow_up = AffineDynamics(1e200 * np.eye(4), dyn.B)
    with pytest.raises(DivergenceError, match="iteration 0"):
        with np.errstate(over="ignore", invalid="ignore"):
            ilqg(blow_up, cost, x0, U0)
    plan = ilqg(dyn, _ConcaveCost(cost, calls=0), x0, U0)
    assert not plan.converged and plan.info.stop_reason == "regularization_overflow"
    # the callback also sees the iteration whose backward pass overflowed
    records: list[Any] = []
    again = solve(OptimalControlProblem(dyn, _ConcaveCost(cost, calls=0), x0), ILQGOptions(),
                  init=U0, callback=records.append)
    assert [r.iteration for r in records] == list(range(1, again.iterations + 1))
    assert not records[-1].accepted and again.info.stop_reason == "regularization_overflow"


def test_bad_inputs_raise_package_errors() -> None:
    dyn, cost, x0 = random_lq_problem(31)
    U0 = np.zeros((20, 2))
    with pytest.raises(ShapeError, match=r"init controls U \(one row per step of the"):
        ilqg(dyn, cost, x0, np.zeros((19, 2)))
    with pytest.raises(ShapeError, match=r"init controls U \(one row per step of the"):
        ilqg(dyn, cost, x0, np.zeros((20, 3)))
    with pytest.raises(ShapeError, match=r"x0 must have shape \(4,\), got shape \(3,\)"):
        ilqg(dyn, cost, np.zeros(3), U0)
    with pytest.raises(BoundsError,
                       match=r"control bounds: lower bound 1 > upper bound 0 at index 0; each"):
        ilqg(dyn, cost, x0, U0, [1.0, -1.0], [0.0, 1.0])
    with pytest.raises(ShapeError,
                       match=r"control bounds lower bound must have shape \(2,\), got shape"):
        ilqg(dyn, cost, x0, U0, [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
    with pytest.raises(ConfigError, match=r"ILQGOptions\.max_iter must be an integer >= 1, got 0"):
        ILQGOptions(max_iter=0)
    with pytest.raises(ConfigError,
                       match=r"ILQGOptions\.alphas must be a non-empty tuple of step sizes in"):
        ILQGOptions(alphas=(1.0, 2.0))
    with pytest.raises(ConfigError, match=r"ILQGOptions\.reg_type must be one of"):
        ILQGOptions(reg_type="other")
    with pytest.raises(ShapeError, match=r"state_cov must have shape \(4, 4\), got shape \(3, 3\)"):
        ilqg(dyn, cost, x0, U0, noise=NoiseModel(state_cov=np.eye(3)))
    with pytest.raises(ConfigError, match=r"control_multiplicative_std must be non-negative"):
        ilqg(dyn, cost, x0, U0, noise=NoiseModel(control_multiplicative_std=np.array([-1.0, 0.0])))
    # scalar limits broadcast to every control
    plan = ilqg(dyn, cost, x0, U0, -0.1, 0.1)
    assert np.all(np.abs(plan.u) <= 0.1) and plan.u_low.shape == (2,)


class _RaisingDynamics(AffineDynamics):
    """Raises DivergenceError (like OdeDynamics on NaN) once a state exceeds 10."""

    def step(self, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        out = super().step(x, u)
        if np.any(np.abs(out) > 10.0):
            raise DivergenceError("state too large")
        return out


@pytest.mark.parametrize("dyn_cls", [AffineDynamics, _RaisingDynamics])
def test_forward_pass_stops_diverging_rollouts_only(dyn_cls: type) -> None:
    from ocskills.control.ilqg.forward import forward_pass

    dyn = dyn_cls(1.1 * np.eye(2), np.eye(2))
    T = 30
    X, U = np.zeros((T + 1, 2)), np.zeros((T, 2))
    k = np.ones((T, 2))
    K = np.zeros((T, 2, 2))
    alphas = np.array([1.0, 1e-3])
    Xn, Un = forward_pass(dyn, X, U, k, K, alphas, np.full(2, -np.inf), np.full(2, np.inf),
                          max_state=20.0)
    assert np.all(np.isnan(Xn[0, -1]))  # the large step diverged and was stopped
    assert np.all(np.isfinite(Xn[1])) and np.all(np.isfinite(Un[1]))
    # the surviving rollout is exactly the serial one
    Xs, _ = forward_pass(dyn, X, U, k, K, alphas[1:], np.full(2, -np.inf), np.full(2, np.inf))
    np.testing.assert_array_equal(Xs[0], Xn[1])


def test_backward_pass_value_hessians_stay_symmetric_psd_on_long_unstable_horizons() -> None:
    """Round-off asymmetry must not grow along unstable dynamics (regression)."""
    rng = np.random.default_rng(40)
    T, n, m = 300, 4, 2
    M = rng.standard_normal((n, n))
    A = np.broadcast_to(M * 1.2 / np.max(np.abs(np.linalg.eigvals(M))), (T, n, n))
    B = np.broadcast_to(rng.standard_normal((n, m)), (T, n, m))
    lxx = np.broadcast_to(0.01 * np.eye(n), (T + 1, n, n)).copy()
    lxx[T] = 100.0 * np.eye(n)
    model = QuadraticModel(np.zeros(T + 1), rng.standard_normal((T + 1, n)),
                           rng.standard_normal((T, m)), lxx,
                           np.broadcast_to(1e-3 * np.eye(m), (T, m, m)).copy(),
                           np.zeros((T, m, n)))
    bp = backward_pass(A, B, model, np.zeros((T, m)), -0.1 * np.ones(m), 0.1 * np.ones(m))
    assert bp.failed_step is None and np.any(~bp.free)
    np.testing.assert_array_equal(bp.Vxx, np.swapaxes(bp.Vxx, 1, 2))
    eig = np.linalg.eigvalsh(bp.Vxx)
    assert np.all(eig.min(axis=1) >= -1e-9 * np.abs(eig).max(axis=1))  # PSD up to round-off


def test_noise_model_with_box_limits() -> None:
    dyn, cost, x0 = random_lq_problem(22, unstable=True)
    lo, hi = np.array([-0.5, -0.5]), np.array([0.5, 0.5])
    noise = NoiseModel(0.01 * np.eye(4), control_std=np.array([0.1, 0.1]),
                       control_multiplicative_std=np.array([0.3, 0.3]))
    plan = ilqg(dyn, cost, 3.0 * x0, np.zeros((20, 2)), lo, hi, noise=noise)
    assert plan.converged and np.all(plan.u >= lo) and np.all(plan.u <= hi)
    assert plan.info.expected_cost is not None  # planned under noise
    assert plan.info.expected_cost > plan.cost  # noise only adds expected cost
    det = ilqg(dyn, cost, 3.0 * x0, np.zeros((20, 2)), lo, hi)
    assert det.cost <= plan.cost + 1e-9  # the deterministic plan is best without noise


def test_torque_limit_penalty_converges_to_the_box_solution() -> None:
    """iLQG on QuadraticCost + TorqueLimitCost (ch. 8 appendix): error O(1 / weight)."""
    from ocskills.control.costs.limit_costs import TorqueLimitCost
    from ocskills.control.costs.sum_cost import SumCost

    dyn, cost, x0 = random_lq_problem(10, unstable=True)
    x0 = 3.0 * x0
    lo, hi = np.array([-0.5, -0.3]), np.array([0.4, 0.6])
    tight = ILQGOptions(tol_fun=1e-13, tol_grad=1e-10, max_iter=200)
    box = ilqg(dyn, cost, x0, np.zeros((20, 2)), lo, hi, options=tight)
    errors = []
    for weight in (1e4, 1e6):
        pen = ilqg(dyn, SumCost(cost, TorqueLimitCost(lo, hi, weight, 20, 4)), x0,
                   np.zeros((20, 2)), options=tight)
        assert pen.converged
        errors.append(np.max(np.abs(pen.u - box.u)))
    assert errors[1] < 1e-5  # the penalty solution approaches the box-constrained optimum
    assert 30.0 < errors[0] / errors[1] < 300.0  # at the rate 1 / weight


def test_line_search_batches_keep_the_order_of_the_step_sizes() -> None:
    alphas = np.array(ILQGOptions().alphas)
    for parallel in (False, True):
        for compiled in (False, True):
            batches = line_search_batches(alphas, parallel, compiled)
            np.testing.assert_array_equal(np.concatenate(batches), alphas)  # exact
    assert len(line_search_batches(alphas, True, False)) == 1
    assert [b.size for b in line_search_batches(alphas, True, True)] == [1, 2, alphas.size - 3]
    assert [b.size for b in line_search_batches(alphas[:2], True, True)] == [1, 1]


def test_growing_line_search_batches_give_the_serial_plan_on_compiled_dynamics() -> None:
    dt, T = 0.05, 60
    spec = robot_spec("pendulum")
    dyn = SymbolicModel.from_spec(spec).discrete(dt, "semi_implicit_euler")  # compiled step
    cost = QuadraticCost(dt * np.diag([0.1, 0.01]), dt * 0.01 * np.eye(1), T,
                         Q_final=np.diag([100.0, 10.0]))
    lim = spec.torque_limits
    args = (dyn, cost, np.array([np.pi, 0.0]), np.full((T, 1), 0.5), -lim, lim)  # swing-up
    staged = ilqg(*args, options=ILQGOptions(max_iter=40))
    serial = ilqg(*args, options=ILQGOptions(max_iter=40, parallel_line_search=False))
    assert any(a < 1.0 for a in staged.info.alpha_history)  # later batches were used
    assert staged.info.alpha_history == serial.info.alpha_history
    # each rollout is the same computation alone or in a batch: equal up to 1e-12 relative
    np.testing.assert_allclose(staged.u, serial.u, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(staged.K, serial.K, rtol=1e-12, atol=1e-12)
    assert staged.info.calls.forward <= serial.info.calls.forward
    # batches [alpha_0], [alpha_1, alpha_2], [alpha_3, ...]: one rollout call each, as far as
    # the accepted step (all three when rejected), plus the initial rollout
    alphas = ILQGOptions().alphas
    batches = [1 if a == alphas[0] else 2 if a in alphas[1:3] else 3
               for a in staged.info.alpha_history]
    assert max(batches) > 1 and staged.info.calls.forward == 1 + sum(batches)
