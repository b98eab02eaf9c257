"""Via-point cost of eqs. (8.2)-(8.4): derivatives, theta layout, 1/dt factor, phases, errors."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.control.costs.trajectory_cost import QuadraticModel, TrajectoryCost
from ocskills.control.lq.riccati import solve_tvlqr
from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.movement.pmp.viapoint_cost import ViaPointCost, straight_line_initialization


def _fd_model(cost: TrajectoryCost, X: FloatArray, U: FloatArray,
              eps: float = 1e-5) -> QuadraticModel:
    """Central differences; step t depends on (x_t, u_t) only, so perturb all steps at once."""
    T, n_x, n_u = U.shape[0], X.shape[1], U.shape[1]
    lx, lu = np.zeros((T + 1, n_x)), np.zeros((T, n_u))
    lxx, luu, lux = np.zeros((T + 1, n_x, n_x)), np.zeros((T, n_u, n_u)), np.zeros((T, n_u, n_x))
    for j in range(n_x):
        d = np.zeros_like(X)
        d[:, j] = eps
        lx[:, j] = (cost.values(X + d, U) - cost.values(X - d, U)) / (2 * eps)
        mp, mm = cost.quadratize(X + d, U), cost.quadratize(X - d, U)
        lxx[:, :, j] = (mp.lx - mm.lx) / (2 * eps)
        lux[:, :, j] = (mp.lu - mm.lu) / (2 * eps)
    for j in range(n_u):
        d = np.zeros_like(U)
        d[:, j] = eps
        lu[:, j] = (cost.values(X, U + d) - cost.values(X, U - d))[:-1] / (2 * eps)
        mp, mm = cost.quadratize(X, U + d), cost.quadratize(X, U - d)
        luu[:, :, j] = (mp.lu - mm.lu) / (2 * eps)
    return QuadraticModel(cost.values(X, U), lx, lu, lxx, luu, lux)


def _random_cost(rng: np.random.Generator, T: int = 40, dt: float = 0.01) -> ViaPointCost:
    N, n_q, n_u = 3, 2, 2
    return ViaPointCost.from_log(
        goals=rng.standard_normal((N, n_q)),
        log_precisions=rng.uniform(-2, 3, (N, 2 * n_q)),
        log_control_costs=rng.uniform(-4, 0, (N, n_u)),
        durations=[0.12, 0.15],
        dt=dt,
        horizon=T,
    )


def test_viapoint_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(0)
    cost = _random_cost(rng)
    assert isinstance(cost, TrajectoryCost)
    X, U = rng.standard_normal((41, 4)), rng.standard_normal((40, 2))
    model = cost.quadratize(X, U)
    ref = _fd_model(cost, X, U)
    for name in QuadraticModel._fields:
        a, b = getattr(model, name), getattr(ref, name)
        scale = max(1.0, np.abs(b).max())
        assert np.abs(a - b).max() / scale < 1e-6, name  # 1e-6 relative


def test_theta_equals_explicit_construction() -> None:
    rng = np.random.default_rng(1)
    n_q, n_u, dt, T = 2, 2, 0.01, 50
    g = rng.standard_normal((2, n_q))
    r = rng.uniform(-1, 2, (2, 2 * n_q))
    h = rng.uniform(-3, -1, (2, n_u))
    d1 = 0.3
    explicit = ViaPointCost(g, np.exp(r), np.exp(h), [d1], dt, T)
    # learned layout (g^[N], d^[N] fixed): [d1, g1, r1, h1, r2, h2]
    theta = np.concatenate([[d1], g[0], r[0], h[0], r[1], h[1]])
    assert theta.size == ViaPointCost.theta_size(2, n_q, n_u, fixed_final=True)
    learned = ViaPointCost.from_theta(theta, n_q=n_q, n_u=n_u, dt=dt, horizon=T, final_goal=g[1])
    # full layout of eq. (8.4): [d1, g1, r1, h1, d2, g2, r2, h2] with d1 + d2 = T dt
    full = np.concatenate([[d1], g[0], r[0], h[0], [T * dt - d1], g[1], r[1], h[1]])
    complete = ViaPointCost.from_theta(full, n_q=n_q, n_u=n_u, dt=dt, horizon=T)
    X, U = rng.standard_normal((T + 1, 2 * n_q)), rng.standard_normal((T, n_u))
    for other in (learned, complete):
        np.testing.assert_allclose(other.values(X, U), explicit.values(X, U), rtol=1e-14)
        for a, b in zip(other.quadratize(X, U), explicit.quadratize(X, U), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-14)
    np.testing.assert_allclose(learned.to_theta(), theta, rtol=1e-14)
    # AICO's form x^T R x - 2 r^T x + u^T H u + const reproduces the values (1e-10 relative)
    Ra, ra, Ha = explicit.aico_terms()
    const = np.einsum("ti,tij,tj->t", explicit.x_ref, Ra, explicit.x_ref)
    form = np.einsum("ti,tij,tj->t", X, Ra, X) - 2 * np.einsum("ti,ti->t", ra, X) + const
    form[:-1] += np.einsum("ti,tij,tj->t", U, Ha, U)
    np.testing.assert_allclose(form, explicit.values(X, U), rtol=1e-10)
    np.testing.assert_allclose(complete.to_theta(fixed_final=False), full, rtol=1e-14)
    # velocities of the via-points are fixed to zero
    np.testing.assert_array_equal(explicit.phases.goals[:, n_q:], 0.0)
    np.testing.assert_array_equal(explicit.phases.goals[:, :n_q], g)


def test_one_over_dt_factor_sits_exactly_at_the_via_point_step() -> None:
    # the thesis' 1-D via-point task: t_v = 0.3 s, T = 0.5 s, dt = 10 ms
    dt, T = 0.01, 50
    R = np.array([[3.0, 0.5], [7.0, 2.0]])
    H = np.array([[1e-3], [2e-3]])
    cost = ViaPointCost([[-0.2], [1.0]], R, H, [0.3], dt, T)
    np.testing.assert_array_equal(cost.phases.ends, [30, 50])
    w = cost.state_weights
    np.testing.assert_allclose(w[30], R[0] / dt, rtol=1e-15)
    np.testing.assert_allclose(w[50], R[1] / dt, rtol=1e-15)
    np.testing.assert_allclose(w[[0, 1, 29]], np.tile(R[0], (3, 1)), rtol=1e-15)
    np.testing.assert_allclose(w[[31, 40, 49]], np.tile(R[1], (3, 1)), rtol=1e-15)
    # step 30 (t = 0.3 s) is the last of phase 1: its reference and control cost are phase 1's
    np.testing.assert_array_equal(cost.x_ref[30], [-0.2, 0.0])
    np.testing.assert_array_equal(cost.x_ref[31], [1.0, 0.0])
    assert cost.control_weights[30, 0] == H[0, 0] and cost.control_weights[31, 0] == H[1, 0]
    # a displacement of x_30 alone costs R^[1]/dt delta^2; of x_29 only R^[1] delta^2
    X = cost.x_ref.copy()
    U = np.zeros((T, 1))
    assert cost.total(X, U) == 0.0
    for t, factor in ((30, 1 / dt), (29, 1.0), (50, 1 / dt), (49, 1.0)):
        Xd = X.copy()
        Xd[t, 0] += 0.1
        phase = 0 if t <= 30 else 1
        assert cost.total(Xd, U) == pytest.approx(R[phase, 0] * factor * 0.01, rel=1e-12)


def test_via_point_only_state_cost() -> None:
    dt, T = 0.01, 50
    R = np.array([[3.0, 0.5], [7.0, 2.0]])
    H = np.array([[1e-3], [2e-3]])
    full = ViaPointCost([[-0.2], [1.0]], R, H, [0.3], dt, T)
    via = ViaPointCost([[-0.2], [1.0]], R, H, [0.3], dt, T, running_state_cost=False)
    # the via-point steps keep R / dt, every other step has no state cost (exact)
    np.testing.assert_array_equal(via.state_weights[[30, 50]], full.state_weights[[30, 50]])
    others = np.setdiff1d(np.arange(T + 1), [30, 50])
    np.testing.assert_array_equal(via.state_weights[others], 0.0)
    np.testing.assert_array_equal(via.control_weights, full.control_weights)
    # the cost of any trajectory is the full cost minus the running state terms (1e-12)
    rng = np.random.default_rng(3)
    X, U = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    running = np.sum(full.state_weights[others] * (X[others] - full.x_ref[others]) ** 2)
    assert via.total(X, U) == pytest.approx(full.total(X, U) - running, rel=1e-12)
    # the option travels through from_theta
    theta = full.to_theta(fixed_final=False)
    again = ViaPointCost.from_theta(theta, n_q=1, n_u=1, dt=dt, horizon=T,
                                    running_state_cost=False)
    np.testing.assert_allclose(again.state_weights, via.state_weights, rtol=1e-12)
    with pytest.raises(ConfigError, match="running_state_cost"):
        ViaPointCost([[-0.2], [1.0]], R, H, [0.3], dt, T, running_state_cost=1)  # type: ignore[arg-type]


def test_rounding_of_phase_ends_and_step_zero() -> None:
    # 0.123 s / 0.01 s = 12.3 -> step 12; 0.127 s -> step 13 (nearest step)
    for d, e in ((0.123, 12), (0.127, 13)):
        cost = ViaPointCost([[0.0], [1.0]], np.ones((2, 2)), np.ones((2, 1)), [d], 0.01, 30)
        assert cost.phases.ends[0] == e
        np.testing.assert_array_equal(cost.phases.phase_of_step()[[0, e, e + 1]], [0, 0, 1])


def test_riccati_plan_approaches_the_via_point_with_its_precision() -> None:
    # double integrator of the via-point task: raising the via-point precision R^[1] drives the
    # LQ optimum through g_v at t_v (step 30, where the 1/dt factor acts)
    dt, T = 0.01, 50
    A = np.broadcast_to([[1.0, dt], [0.0, 1.0]], (T, 2, 2))
    B = np.broadcast_to([[0.5 * dt**2], [dt]], (T, 2, 1))
    Z = np.zeros((T + 1, 2)), np.zeros((T, 1))
    errors = []
    for r in (1e1, 1e3, 1e5, 1e7):
        cost = ViaPointCost([[-0.2], [1.0]], [[r, 1e-6], [1e2, 1e1]], [[1e-4], [1e-4]], [0.3],
                            dt, T)
        plan = solve_tvlqr(A, B, None, cost.quadratize(*Z), np.zeros(2))
        assert plan.cost == pytest.approx(cost.total(plan.x, plan.u), rel=1e-10)
        errors.append(abs(plan.x[30, 0] + 0.2))
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False)), errors
    assert errors[-1] < 1e-2


def test_straight_line_initialization() -> None:
    dt, T = 0.01, 50
    cost = ViaPointCost([[-0.2, 0.4], [1.0, 0.0]], np.ones((2, 4)), np.ones((2, 2)), [0.3], dt, T)
    x0 = np.array([0.0, 0.1, 0.5, -0.5])
    X = straight_line_initialization(x0, cost.phases, dt)
    assert X.shape == (T + 1, 4)
    np.testing.assert_array_equal(X[0], x0)
    np.testing.assert_allclose(X[30], [-0.2, 0.4, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(X[50], [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(X[15], 0.5 * (x0 + X[30]), atol=1e-15)  # linear in between
    np.testing.assert_allclose(X[40], 0.5 * (X[30] + X[50]), atol=1e-15)
    Xv = straight_line_initialization(x0, cost, consistent_velocities=True)
    np.testing.assert_allclose(Xv[:, :2], X[:, :2], atol=1e-15)
    # q_{t+1} - q_t = dt qd_t along the path (t >= 1), 1e-12 absolute
    np.testing.assert_allclose(Xv[2:, :2] - Xv[1:-1, :2], dt * Xv[1:-1, 2:], atol=1e-12)


def test_viapoint_bad_input() -> None:
    g, R, H = np.zeros((2, 1)), np.ones((2, 2)), np.ones((2, 1))
    with pytest.raises(ConfigError, match=r"precisions\[1, 0\].*positive semi-definite"):
        ViaPointCost(g, [[1.0, 1.0], [-1.0, 1.0]], H, [0.2], 0.01, 50)
    with pytest.raises(ConfigError, match="positive definite"):
        ViaPointCost(g, R, [[1.0], [0.0]], [0.2], 0.01, 50)
    with pytest.raises(ConfigError, match="horizon"):
        ViaPointCost(g, R, H, [0.6], 0.01, 50)  # 0.6 s > T dt = 0.5 s
    with pytest.raises(ConfigError, match="must end at the horizon"):
        ViaPointCost(g, R, H, [0.2, 0.2], 0.01, 50)
    with pytest.raises(ConfigError, match="at least one step"):
        ViaPointCost(np.zeros((3, 1)), np.ones((3, 2)), np.ones((3, 1)), [0.1, 0.003], 0.01, 50)
    with pytest.raises(ConfigError, match="> 0"):
        ViaPointCost(g, R, H, [-0.1], 0.01, 50)
    with pytest.raises(ShapeError, match="goals"):
        ViaPointCost(np.zeros((2, 3)), R, H, [0.2], 0.01, 50)
    with pytest.raises(ShapeError, match="durations"):
        ViaPointCost(g, R, H, [0.1, 0.1, 0.1], 0.01, 50)
    with pytest.raises(NonFiniteError, match="precisions"):
        ViaPointCost(g, [[np.nan, 1.0], [1.0, 1.0]], H, [0.2], 0.01, 50)
    with pytest.raises(ShapeError, match="valid lengths"):
        ViaPointCost.from_theta(np.zeros(7), n_q=1, n_u=1, dt=0.01, horizon=50, final_goal=[1.0])
    with pytest.raises(NonFiniteError, match="theta"):
        ViaPointCost.from_theta(np.full(8, np.nan), n_q=1, n_u=1, dt=0.01, horizon=50,
                                final_goal=[1.0])
    with pytest.raises(ConfigError, match="dt"):
        ViaPointCost(g, R, H, [0.2], 0.0, 50)


def test_from_theta_of_one_phase_and_its_messages_in_full() -> None:
    """One phase in both layouts (only ``[r^N, h^N]`` with the final goal fixed; one full
    block ending at T); the valid lengths, a 2-D theta and the final goal named in full."""
    dt, T = 0.01, 50
    r, h = np.array([1.0, -1.0]), np.array([-2.0])
    fixed = ViaPointCost.from_theta(np.concatenate([r, h]), n_q=1, n_u=1, dt=dt, horizon=T,
                                    final_goal=[0.7])
    full = ViaPointCost.from_theta(np.concatenate([[T * dt], [0.7], r, h]), n_q=1, n_u=1,
                                   dt=dt, horizon=T)
    for cost in (fixed, full):
        np.testing.assert_array_equal(cost.phases.ends, [T])
        np.testing.assert_array_equal(cost.phases.goals, [[0.7, 0.0]])
        np.testing.assert_allclose(cost.state_weights[0], np.exp(r), rtol=1e-15)
        np.testing.assert_allclose(cost.state_weights[T], np.exp(r) / dt, rtol=1e-15)
        np.testing.assert_allclose(cost.control_weights[:, 0], np.exp(-2.0), rtol=1e-15)
    with pytest.raises(ShapeError, match=r"^theta \(valid lengths \[3, 8, 13\], \.\.\.\) must "
                                         r"have shape \(8,\), got shape \(7,\)$"):
        ViaPointCost.from_theta(np.zeros(7), n_q=1, n_u=1, dt=dt, horizon=T, final_goal=[1.0])
    with pytest.raises(ShapeError, match=r"^theta \(valid lengths \[5, 10, 15\], \.\.\.\) must "
                                         r"have shape \(10,\), got shape \(7,\)$"):
        ViaPointCost.from_theta(np.zeros(7), n_q=1, n_u=1, dt=dt, horizon=T)
    with pytest.raises(ShapeError, match=r"^theta must have shape \(any,\), got shape \(1, 8\)$"):
        ViaPointCost.from_theta(np.zeros((1, 8)), n_q=1, n_u=1, dt=dt, horizon=T,
                                final_goal=[1.0])
    with pytest.raises(ShapeError, match=r"^final_goal must have shape \(1,\), got shape \(2,\)$"):
        ViaPointCost.from_theta(np.zeros(8), n_q=1, n_u=1, dt=dt, horizon=T,
                                final_goal=[1.0, 2.0])


def test_from_log_default_and_construction_messages_in_full() -> None:
    """``from_log`` keeps the running state cost by default; every bad argument named."""
    g, r, h = [[-0.2], [1.0]], np.zeros((2, 2)), np.zeros((2, 1))
    cost = ViaPointCost.from_log(g, r, h, [0.3], 0.01, 50)
    assert cost.running_state_cost is True
    np.testing.assert_array_equal(cost.state_weights[[0, 29, 31, 49]], 1.0)  # exp(0) inside
    with pytest.raises(ShapeError,
                       match=r"^log_precisions must have shape \(any, any\), got shape \(2,\)$"):
        ViaPointCost.from_log(g, np.zeros(2), h, [0.3], 0.01, 50)
    with pytest.raises(ShapeError,
                       match=r"^log_control_costs must have shape \(any, any\), got shape \(2,\)$"):
        ViaPointCost.from_log(g, r, np.zeros(2), [0.3], 0.01, 50)
    R, H = np.ones((2, 2)), np.ones((2, 1))
    with pytest.raises(ShapeError, match=r"^durations must have shape \(1,\), got shape \(3,\)$"):
        ViaPointCost(g, R, H, [0.1, 0.1, 0.1], 0.01, 50)
    with pytest.raises(ConfigError,
                       match=r"^durations\[0\] = 0 s; every phase duration must be > 0$"):
        ViaPointCost(g, R, H, [0.0], 0.01, 50)
    with pytest.raises(ShapeError, match=r"^goals must have shape \(2, 1\), got shape \(2, 3\)$"):
        ViaPointCost(np.zeros((2, 3)), R, H, [0.3], 0.01, 50)


def test_phase_and_step_checks_name_the_first_bad_entry_in_full() -> None:
    """Durations, horizon and dt: each boundary on both sides, each message in full."""
    g2, g3 = [[-0.2], [1.0]], [[-0.2], [0.5], [1.0]]
    R2, H2, R3, H3 = np.ones((2, 2)), np.ones((2, 1)), np.ones((3, 2)), np.ones((3, 1))
    with pytest.raises(ConfigError,
                       match=r"^durations\[1\] = -0\.1 s; every phase duration must be > 0$"):
        ViaPointCost(g3, R3, H3, [0.1, -0.1], 0.01, 50)
    with pytest.raises(ConfigError, match=re.escape(
            "the first 1 phase durations sum to 0.5 s (step 50), which does not leave the last "
            "phase inside the horizon T dt = 0.5 s; they must sum to less than 0.495 s")):
        ViaPointCost(g2, R2, H2, [0.5], 0.01, 50)
    with pytest.raises(ConfigError, match=re.escape(
            "the 3 phase durations sum to 0.3 s (step 30), but the last phase must end at the "
            "horizon T dt = 0.5 s (step 50)")):
        ViaPointCost(g3, R3, H3, [0.1, 0.1, 0.1], 0.01, 50)
    with pytest.raises(ConfigError, match=r"^phase 2 covers 0 steps after rounding to dt = 0\.01 "
                                          r"s; every phase must cover at least one step$"):
        ViaPointCost(g3, R3, H3, [0.01, 0.003], 0.01, 50)  # ends 1, 1: phase 1 has one step
    one = ViaPointCost([[1.0]], [[1.0, 1.0]], [[1.0]], [], 0.01, 1)  # T = 1, one phase
    np.testing.assert_array_equal(one.phases.ends, [1])
    for horizon in (0, 2.5, True):
        with pytest.raises(ConfigError,
                           match=rf"^horizon must be a positive integer, got {horizon!r}$"):
            ViaPointCost(g2, R2, H2, [0.3], 0.01, horizon)  # type: ignore[arg-type]
    for dt in (0.0, -0.01, np.inf):
        with pytest.raises(ConfigError,
                           match=rf"^dt must be a positive time step \[s\], got {dt!r}$"):
            ViaPointCost(g2, R2, H2, [0.3], dt, 50)
    with pytest.raises(ShapeError, match=r"^precisions must have shape \(any, any\), got shape "
                                         r"\(2,\)$"):
        ViaPointCost(g2, np.ones(2), H2, [0.3], 0.01, 50)


def test_array_arguments_named_in_full() -> None:
    """Phase count, the per-phase arrays and the first negative precision, in full."""
    g2, R2, H2 = [[-0.2], [1.0]], np.ones((2, 2)), np.ones((2, 1))
    with pytest.raises(ConfigError, match=r"^a via-point cost needs at least one phase$"):
        ViaPointCost(np.zeros((0, 1)), np.zeros((0, 2)), np.zeros((0, 1)), [], 0.01, 50)
    with pytest.raises(ShapeError,
                       match=r"^control_costs must have shape \(2, any\), got shape \(3, 1\)$"):
        ViaPointCost(g2, R2, np.ones((3, 1)), [0.3], 0.01, 50)
    with pytest.raises(ShapeError, match=r"^goals must have shape \(2, any\), got shape \(3, 1\)$"):
        ViaPointCost(np.zeros((3, 1)), R2, H2, [0.3], 0.01, 50)
    with pytest.raises(ShapeError,
                       match=r"^durations must have shape \(any,\), got shape \(1, 1\)$"):
        ViaPointCost(g2, R2, H2, [[0.3]], 0.01, 50)
    # the first negative entry is named, not the first entry below 1 or the first zero
    with pytest.raises(ConfigError, match=r"^precisions\[1, 0\] = -1: R must be positive "
                                          r"semi-definite \(diagonal entries >= 0\)$"):
        ViaPointCost(g2, [[0.5, 0.0], [-1.0, 1.0]], H2, [0.3], 0.01, 50)
    with pytest.raises(ConfigError, match=r"^control_costs\[1, 0\] = 0: H must be positive "
                                          r"definite \(diagonal entries > 0\)$"):
        ViaPointCost(g2, R2, [[0.5], [0.0]], [0.3], 0.01, 50)


def test_straight_line_arguments_and_its_time_step() -> None:
    """A given ``dt`` scales the consistent velocities (slope / dt); bad inputs named in full."""
    cost = ViaPointCost([[-0.2], [1.0]], np.ones((2, 2)), np.ones((2, 1)), [0.3], 0.01, 50)
    x0 = np.array([0.0, 0.0])
    own = straight_line_initialization(x0, cost, consistent_velocities=True)
    half = straight_line_initialization(x0, cost, 0.02, consistent_velocities=True)
    np.testing.assert_allclose(half[1:, 1], 0.5 * own[1:, 1], rtol=1e-15)  # slope / (2 dt)
    np.testing.assert_allclose(own[1, 1], -0.2 / 0.3, rtol=1e-12)  # (g1 - q0) / t_1
    with pytest.raises(ShapeError, match=r"^x0 must have shape \(2,\), got shape \(3,\)$"):
        straight_line_initialization(np.zeros(3), cost)
    odd = ViaPointCost(np.zeros((2, 3)), np.ones((2, 3)), np.ones((2, 1)), [0.3], 0.01, 50)
    with pytest.raises(ConfigError, match=r"^consistent_velocities needs states x = \[q, qd\] "
                                          r"\(even n_x\)$"):
        straight_line_initialization(np.zeros(3), odd, consistent_velocities=True)
