"""Finite-horizon TV-LQR against an independent dense KKT solve, python-control and Monte Carlo."""

from __future__ import annotations

import control
import numpy as np
import pytest

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.lq.riccati import (
    expected_cost,
    lq_model,
    model_values,
    riccati_backward,
    solve_lq,
    solve_tvlqr,
)
from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.core.types import FloatArray

_Problem = tuple[FloatArray, FloatArray, FloatArray, QuadraticModel, FloatArray, FloatArray,
                 FloatArray]


def _random_problem(rng: np.random.Generator, T: int, n_x: int, n_u: int,
                    unstable: bool) -> _Problem:
    """Time-varying affine dynamics and a strictly convex model around a random nominal."""
    A0 = rng.standard_normal((n_x, n_x))
    rho = np.max(np.abs(np.linalg.eigvals(A0)))
    A0 *= (1.3 if unstable else 0.8) / rho
    A = A0 + 0.05 * rng.standard_normal((T, n_x, n_x))
    B = rng.standard_normal((T, n_x, n_u))
    c = 0.3 * rng.standard_normal((T, n_x))
    n = n_x + n_u
    M = rng.standard_normal((T + 1, n, n))
    H = np.einsum("tij,tkj->tik", M, M) + 0.1 * np.eye(n)  # PD joint Hessians
    model = QuadraticModel(
        value=rng.standard_normal(T + 1),
        lx=rng.standard_normal((T + 1, n_x)),
        lu=rng.standard_normal((T, n_u)),
        lxx=H[:, :n_x, :n_x].copy(),
        luu=H[:-1, n_x:, n_x:].copy(),
        lux=H[:-1, n_x:, :n_x].copy(),
    )
    X_nom = rng.standard_normal((T + 1, n_x))
    U_nom = rng.standard_normal((T, n_u))
    x0 = rng.standard_normal(n_x)
    return A, B, c, model, X_nom, U_nom, x0


def _kkt_solve(A: FloatArray, B: FloatArray, c: FloatArray, model: QuadraticModel,
               X_nom: FloatArray, U_nom: FloatArray, x0: FloatArray,
               t0: int = 0) -> tuple[FloatArray, FloatArray, float]:
    """Minimize the tail from step t0 (x_t0 = x0) by one dense KKT solve over all x, u."""
    T, n_x, n_u = A.shape[0], A.shape[1], B.shape[2]
    S = T - t0
    nz = (S + 1) * n_x + S * n_u

    def xi(t: int) -> slice:  # index of x_t in z
        return slice((t - t0) * n_x, (t - t0 + 1) * n_x)

    def ui(t: int) -> slice:
        off = (S + 1) * n_x
        return slice(off + (t - t0) * n_u, off + (t - t0 + 1) * n_u)

    H = np.zeros((nz, nz))
    g = np.zeros(nz)
    zn = np.zeros(nz)
    for t in range(t0, T + 1):
        H[xi(t), xi(t)] = model.lxx[t]
        g[xi(t)] = model.lx[t]
        zn[xi(t)] = X_nom[t]
    for t in range(t0, T):
        H[ui(t), ui(t)] = model.luu[t]
        H[ui(t), xi(t)] = model.lux[t]
        H[xi(t), ui(t)] = model.lux[t].T
        g[ui(t)] = model.lu[t]
        zn[ui(t)] = U_nom[t]
    G = np.zeros(((S + 1) * n_x, nz))
    b = np.zeros((S + 1) * n_x)
    G[:n_x, xi(t0)] = np.eye(n_x)
    b[:n_x] = x0
    for t in range(t0, T):
        rows = slice((t - t0 + 1) * n_x, (t - t0 + 2) * n_x)
        G[rows, xi(t + 1)] = np.eye(n_x)
        G[rows, xi(t)] = -A[t]
        G[rows, ui(t)] = -B[t]
        b[rows] = c[t]
    kkt = np.block([[H, G.T], [G, np.zeros((G.shape[0], G.shape[0]))]])
    rhs = np.concatenate([H @ zn - g, b])
    z = np.linalg.solve(kkt, rhs)[:nz]
    X = z[: (S + 1) * n_x].reshape(S + 1, n_x)
    U = z[(S + 1) * n_x :].reshape(S, n_u)
    dz = z - zn
    cost = float(0.5 * dz @ H @ dz + g @ dz + model.value[t0:].sum())
    return X, U, cost


def _rel(a: FloatArray, b: FloatArray) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b))
                 / max(float(np.linalg.norm(b)), 1e-300))


@pytest.mark.parametrize("unstable", [False, True])
@pytest.mark.parametrize("seed", [0, 1])
def test_riccati_equals_dense_kkt(unstable: bool, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    T, n_x, n_u = 12, 3, 2
    A, B, c, model, Xn, Un, x0 = _random_problem(rng, T, n_x, n_u, unstable)
    plan = solve_tvlqr(A, B, c, model, x0, Xn, Un)
    X, U, cost = _kkt_solve(A, B, c, model, Xn, Un, x0)
    # tolerance: 1e-9 relative (the issue asks 1e-6 of the planners)
    assert _rel(plan.x, X) < 1e-9
    assert _rel(plan.u, U) < 1e-9
    assert abs(plan.cost - cost) < 1e-9 * abs(cost)
    assert abs(plan.info.optimal_cost - cost) < 1e-9 * abs(cost)
    # gains: the tail problem from step t is affine in x_t, u_t = k_t + K_t x_t
    for t in (0, T // 2, T - 1):
        _, U0, _ = _kkt_solve(A, B, c, model, Xn, Un, np.zeros(n_x), t0=t)
        assert _rel(plan.k[t], U0[0]) < 1e-9
        for j in range(n_x):
            _, Uj, _ = _kkt_solve(A, B, c, model, Xn, Un, np.eye(n_x)[j], t0=t)
            assert _rel(plan.K[t][:, j], Uj[0] - U0[0]) < 1e-9


def test_value_function_matches_tail_costs() -> None:
    rng = np.random.default_rng(7)
    A, B, c, model, Xn, Un, x0 = _random_problem(rng, 8, 2, 1, unstable=True)
    sol = riccati_backward(A, B, c, model, Xn, Un)
    for t in (0, 3, 7, 8):
        x = rng.standard_normal(2)
        if t == 8:
            dx = x - Xn[8]
            ref = model.value[8] + model.lx[8] @ dx + 0.5 * dx @ model.lxx[8] @ dx
        else:
            ref = _kkt_solve(A, B, c, model, Xn, Un, x, t0=t)[2]
        assert abs(sol.value(x, t) - ref) < 1e-9 * max(1.0, abs(ref))  # 1e-9 relative


def test_long_horizon_gains_converge_to_dlqr() -> None:
    rng = np.random.default_rng(3)
    n_x, n_u, T = 4, 2, 400
    A = np.eye(n_x) + 0.1 * rng.standard_normal((n_x, n_x))  # unstable in general
    B = 0.5 * rng.standard_normal((n_x, n_u))
    Q = np.diag(rng.uniform(0.5, 2.0, n_x))
    R = np.diag(rng.uniform(0.5, 2.0, n_u))
    K_dlqr, S_dlqr, _ = control.dlqr(A, B, Q, R)
    model = lq_model(Q, R, T)  # thesis convention x^T Q x + u^T R u
    sol = riccati_backward(np.broadcast_to(A, (T, n_x, n_x)), np.broadcast_to(B, (T, n_x, n_u)),
                           None, model)
    # u = K x here, u = -K x in python-control; tolerance 1e-8 relative
    assert _rel(sol.K[0], -K_dlqr) < 1e-8
    assert _rel(sol.P[0] / 2.0, S_dlqr) < 1e-8  # V = 1/2 x^T P x = x^T S x


def test_expected_cost_matches_monte_carlo() -> None:
    rng = np.random.default_rng(11)
    T, n_x, n_u, N = 20, 2, 1, 4000
    A = np.broadcast_to(np.array([[1.0, 0.1], [0.2, 1.0]]), (T, n_x, n_x))
    B = np.broadcast_to(np.array([[0.0], [0.1]]), (T, n_x, n_u))
    c = np.tile([0.01, -0.02], (T, 1))
    model = lq_model(np.diag([3.0, 0.5]), [[0.2]], T, N=[[0.1, 0.05]], q=[0.4, -0.1], r=[0.3])
    W = np.diag([0.02, 0.05])
    x0 = np.array([0.5, -0.3])
    plan = solve_tvlqr(A, B, c, model, x0, W=W)
    sol = riccati_backward(A, B, c, model)
    assert plan.info.expected_cost == pytest.approx(expected_cost(sol, x0, W), rel=1e-12)
    # Monte Carlo, all N rollouts batched
    L = np.linalg.cholesky(W)
    X = np.tile(x0, (N, 1))
    total = np.zeros(N)
    Q2, R2, N2 = model.lxx, model.luu, model.lux
    for t in range(T):
        Ut = plan.k[t] + X @ plan.K[t].T
        total += (0.5 * np.einsum("ni,ij,nj->n", X, Q2[t], X) + X @ model.lx[t]
                  + 0.5 * np.einsum("ni,ij,nj->n", Ut, R2[t], Ut) + Ut @ model.lu[t]
                  + np.einsum("ni,ij,nj->n", Ut, N2[t], X))
        X = X @ A[t].T + Ut @ B[t].T + c[t] + rng.standard_normal((N, n_x)) @ L.T
    total += 0.5 * np.einsum("ni,ij,nj->n", X, Q2[T], X) + X @ model.lx[T]
    se = total.std(ddof=1) / np.sqrt(N)
    assert plan.info.expected_cost is not None  # W given: the plan carries E[J]
    assert abs(total.mean() - plan.info.expected_cost) < 3 * se  # 3 standard errors
    # the noise term is a real contribution, not lost in the error bars
    assert plan.info.expected_cost - plan.cost > 5 * se


def test_initial_state_covariance_term() -> None:
    rng = np.random.default_rng(4)
    A, B, c, model, _, _, x0 = _random_problem(rng, 5, 2, 1, unstable=False)
    sol = riccati_backward(A, B, c, model)
    S0 = np.diag([0.3, 0.1])
    W = np.zeros((2, 2))
    # E[V_0(x0 + e)] over e ~ N(0, S0) by exact Gaussian quadrature on the quadratic
    ref = sol.value(x0) + 0.5 * np.trace(sol.P[0] @ S0)
    assert expected_cost(sol, x0, W, x0_cov=S0) == pytest.approx(ref, rel=1e-12)


class _Linear:
    """x' = A x + B u + c as a Dynamics (exact Jacobians)."""

    n_x, n_u, dt = 2, 1, 0.1

    def __init__(self) -> None:
        self.A = np.array([[1.0, 0.1], [0.3, 0.95]])
        self.B = np.array([[0.0], [0.1]])
        self.c = np.array([0.02, -0.01])

    def step(self, x: FloatArray, u: FloatArray) -> FloatArray:
        return x @ self.A.T + u @ self.B.T + self.c

    def jacobians(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        n = x.shape[0]
        return np.broadcast_to(self.A, (n, 2, 2)), np.broadcast_to(self.B, (n, 2, 1))


def test_solve_lq_with_linearization_and_nominal_model() -> None:
    from ocskills.control.costs.quadratic_cost import QuadraticCost

    dyn = _Linear()
    T = 15
    rng = np.random.default_rng(5)
    Xn, Un = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    cost = QuadraticCost(np.diag([1.0, 0.2]), [[0.05]], T, x_ref=[1.0, 0.0])
    x0 = np.array([0.0, 0.1])
    lin = linearize_trajectory(dyn, Xn, Un)
    plan = solve_lq(lin, cost.quadratize(Xn, Un), x0, Xn, Un)
    ref = solve_lq((lin.A, lin.B, lin.c), cost.quadratize(np.zeros_like(Xn), np.zeros_like(Un)),
                   x0)
    # an exact quadratic expanded anywhere gives the same LQ problem (1e-9 relative)
    assert _rel(plan.u, ref.u) < 1e-9
    assert plan.cost == pytest.approx(cost.total(plan.x, plan.u), rel=1e-9)
    assert plan.cost == pytest.approx(ref.cost, rel=1e-9)
    # the plan's trajectory is feasible for the real dynamics
    assert np.allclose(dyn.step(plan.x[:-1], plan.u), plan.x[1:], atol=1e-12)
    assert model_values(cost.quadratize(Xn, Un), plan.x, plan.u, Xn, Un).shape == (T + 1,)


def test_indefinite_quu_names_the_step() -> None:
    T = 6
    A = np.broadcast_to(np.eye(2), (T, 2, 2))
    B = np.zeros((T, 2, 1))  # B^T P B = 0: Q_uu = l_uu
    model = lq_model(np.eye(2), np.ones((T, 1, 1)), T)
    model.luu[3] = -1.0
    with pytest.raises(SolverError, match="t=3"):
        riccati_backward(A, B, None, model)


def test_bad_shapes_raise_shape_error() -> None:
    T = 4
    model = lq_model(np.eye(2), np.eye(1), T)
    A = np.broadcast_to(np.eye(2), (T, 2, 2))
    B = np.zeros((T, 2, 1))
    with pytest.raises(ShapeError, match="B"):
        solve_tvlqr(A, np.zeros((T, 3, 1)), None, model, np.zeros(2))
    with pytest.raises(ShapeError, match="x0"):
        solve_tvlqr(A, B, None, model, np.zeros(3))
    with pytest.raises(ShapeError, match="model"):
        solve_tvlqr(A[:3], B[:3], None, model, np.zeros(2))
    with pytest.raises(ShapeError, match="c"):
        solve_tvlqr(A, B, np.zeros((T, 3)), model, np.zeros(2))


def test_expected_cost_under_control_noise_matches_monte_carlo() -> None:
    # the via-point task of ch. 8.3.1: double integrator, sigma = 20 on the applied control,
    # via-point cost (8.3) charged on the applied (noisy) controls
    from ocskills.movement.pmp.viapoint_cost import ViaPointCost

    dt, T, N, sigma = 0.01, 50, 4000, 20.0
    A = np.broadcast_to([[1.0, dt], [0.0, 1.0]], (T, 2, 2))
    B = np.broadcast_to([[0.5 * dt**2], [dt]], (T, 2, 1))
    cost = ViaPointCost([[-0.2], [1.0]], [[1e3, 1e-6], [1e3, 1e1]], [[1e-3], [1e-3]], [0.3],
                        dt, T)
    model = cost.quadratize(np.zeros((T + 1, 2)), np.zeros((T, 1)))
    plan = solve_tvlqr(A, B, None, model, np.zeros(2), control_cov=[[sigma**2]])
    rng = np.random.default_rng(1)
    X = np.zeros((N, T + 1, 2))
    Ua = np.zeros((N, T, 1))
    for t in range(T):
        Ua[:, t] = plan.k[t] + X[:, t] @ plan.K[t].T + sigma * rng.standard_normal((N, 1))
        X[:, t + 1] = X[:, t] @ A[t].T + Ua[:, t] @ B[t].T
    J = (np.sum(cost.state_weights * (X - cost.x_ref) ** 2, axis=(1, 2))
         + np.sum(cost.control_weights * Ua**2, axis=(1, 2)))
    se = J.std(ddof=1) / np.sqrt(N)
    assert plan.info.expected_cost is not None  # control_cov given: the plan carries E[J]
    assert abs(J.mean() - plan.info.expected_cost) < 3 * se  # 3 standard errors
    assert plan.info.expected_cost - plan.cost > 5 * se
    with pytest.raises(ConfigError, match="control_cov needs"):
        expected_cost(riccati_backward(A, B, None, model), np.zeros(2), control_cov=[[1.0]])
