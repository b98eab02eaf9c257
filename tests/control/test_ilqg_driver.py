"""iLQG's driver: regularization schedule, stopping rules and the reported record, by counting.

Written against the surviving mutants of the mutation run of ``solve_ilqg`` and its helpers
(``docs/mutation/control_ilqg_driver.md``). The truths: on a linear-quadratic problem one
iteration with ``mu = 0`` is the Riccati solution and its expected improvement is the actual
one; the schedule of Tassa's ``iLQG.m`` (transcribed here, with ``backward_pass`` as the
oracle of success); each stop after an exact number of iterations; every per-iteration record
equal to the backward pass recomputed at the same trajectory.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from ilqg_lq_problems import AffineDynamics, random_lq_problem

from ocskills.control import OptimalControlProblem, solve
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.backward import NoiseModel, backward_pass
from ocskills.control.ilqg.driver import (
    ILQGOptions,
    ilqg,
    lower_regularization,
    raise_regularization,
    solve_ilqg,
)
from ocskills.control.lq.riccati import solve_lq
from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.types import FloatArray

LO, HI = np.array([-0.5, -0.5]), np.array([0.5, 0.5])


def _rollout(dyn: AffineDynamics, x0: FloatArray, U: FloatArray) -> FloatArray:
    X = np.empty((U.shape[0] + 1, x0.shape[0]))
    X[0] = x0
    for t in range(U.shape[0]):
        X[t + 1] = dyn.step(X[t], U[t])
    return X


def _box_problem() -> tuple[AffineDynamics, QuadraticCost, FloatArray]:
    """Unstable LQ problem whose box ``[-0.5, 0.5]`` needs several iterations (seed 7)."""
    return random_lq_problem(7, unstable=True)


def test_one_iteration_with_mu_zero_is_the_riccati_solution() -> None:
    """LQ problem, seed 3, random start: one Newton step (mu = 0, alpha = 1) is the optimum."""
    dyn, cost, x0 = random_lq_problem(3, unstable=True)
    T = cost.horizon
    U0 = np.random.default_rng(3).standard_normal((T, 2))
    plan = ilqg(dyn, cost, x0, U0, options=ILQGOptions(max_iter=1, mu_init=0.0))
    Z = np.zeros((T + 1, 4)), np.zeros((T, 2))
    ref = solve_lq(linearize_trajectory(dyn, *Z), cost.quadratize(*Z), x0, *Z)
    assert plan.iterations == 1 and plan.info.alpha_history == (1.0,)
    assert plan.info.mu_history == (0.0,) and plan.info.mu == 0.0
    np.testing.assert_allclose(plan.u, ref.u, rtol=0, atol=1e-9)  # 1e-9 absolute
    np.testing.assert_allclose(plan.K, ref.K, rtol=0, atol=1e-9)
    J0 = cost.total(_rollout(dyn, x0, U0), U0)
    assert plan.cost_history[0] == J0 and plan.cost_history[1] == plan.cost
    # the predicted improvement of the full step is the actual one (quadratic), 1e-9 relative
    actual = J0 - plan.cost
    assert abs(plan.info.expected_improvement[0] - actual) < 1e-9 * actual


def test_records_equal_the_backward_pass_at_the_initial_trajectory() -> None:
    """gradient_norm[0], expected_improvement[0] from backward_pass at (X0, U0); 1e-12 rel."""
    dyn, cost, x0 = _box_problem()
    T = cost.horizon
    U0 = np.clip(np.random.default_rng(7).standard_normal((T, 2)), LO, HI)
    plan = ilqg(dyn, cost, x0, U0, LO, HI, options=ILQGOptions(max_iter=1, mu_init=0.25,
                                                                mu_min=0.0))
    X0 = _rollout(dyn, x0, U0)
    A, B, _ = linearize_trajectory(dyn, X0, U0)
    bp = backward_pass(A, B, cost.quadratize(X0, U0), U0, LO, HI, mu=0.25)
    gnorm = np.mean(np.max(np.abs(bp.k) / (np.abs(U0) + 1.0), axis=1))
    assert plan.info.gradient_norm[0] == pytest.approx(gnorm, rel=1e-12, abs=0)
    expected = -(bp.dV[0] + bp.dV[1])
    assert plan.info.expected_improvement[0] == pytest.approx(expected, rel=1e-12, abs=0)
    assert plan.info.mu_history == (0.25,)
    # accepted: mu lowered once (delta 1 -> 1/f), and the free set is the final pass's
    assert plan.info.mu == pytest.approx(0.25 / 1.6, rel=1e-15)
    Xf, Uf = plan.x, plan.u
    A, B, _ = linearize_trajectory(dyn, Xf, Uf)
    final = backward_pass(A, B, cost.quadratize(Xf, Uf), Uf, LO, HI, mu=plan.info.mu)
    assert plan.info.free is not None
    np.testing.assert_array_equal(plan.info.free, final.free)
    np.testing.assert_allclose(plan.K, final.K, rtol=0, atol=1e-12)


class _ShiftedCost:
    """QuadraticCost whose ``l_uu`` is lowered by ``shift`` (a wrong, indefinite Hessian)."""

    def __init__(self, base: QuadraticCost, shift: float) -> None:
        self.base, self.shift = base, shift
        self.horizon = base.horizon

    def values(self, X: FloatArray, U: FloatArray) -> FloatArray:
        return self.base.values(X, U)

    def total(self, X: FloatArray, U: FloatArray) -> float:
        return self.base.total(X, U)

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        model = self.base.quadratize(X, U)
        return model._replace(luu=model.luu - self.shift * np.eye(model.luu.shape[1]))


def _fails(dyn: AffineDynamics, cost: _ShiftedCost, mu: float) -> bool:
    """Whether the backward pass fails at ``mu`` (on an LQ model it depends on ``mu`` only)."""
    T = cost.horizon
    X, U = np.zeros((T + 1, dyn.n_x)), np.zeros((T, dyn.n_u))
    A, B, _ = linearize_trajectory(dyn, X, U)
    return backward_pass(A, B, cost.quadratize(X, U), U, mu=mu).failed_step is not None


def test_regularization_schedule_of_the_driver_is_tassas() -> None:
    """Every iteration's mu against the schedule transcribed (exact: the same float operations).

    LQ problem seed 8 with ``l_uu`` lowered by 2 so that small ``mu`` fails: the driver must
    raise ``mu`` from ``mu_init`` with ``delta = 1`` until the pass succeeds, record that ``mu``,
    and lower it after an accepted step (raise after a rejected one).
    """
    dyn, base, x0 = random_lq_problem(8)
    cost = _ShiftedCost(base, 2.0)
    opts = ILQGOptions(max_iter=6, mu_init=1e-3, tol_fun=0.0, tol_grad=0.0)
    plan = ilqg(dyn, cost, x0, np.zeros((base.horizon, 2)), options=opts)
    assert plan.iterations == len(plan.info.mu_history) == len(plan.info.alpha_history)
    mu, dmu, mus = opts.mu_init, 1.0, []
    n_failed = 0
    for alpha in plan.info.alpha_history:
        while _fails(dyn, cost, mu):
            mu, dmu = raise_regularization(mu, dmu, opts)
            n_failed += 1
        mus.append(mu)
        if np.isnan(alpha):
            mu, dmu = raise_regularization(mu, dmu, opts)
        else:
            mu, dmu = lower_regularization(mu, dmu, opts)
    assert n_failed >= 3  # the start fails a few times
    assert plan.info.mu_history == tuple(mus)
    assert mus[0] > opts.mu_init


def test_stops_after_exactly_max_iter() -> None:
    """The box problem needs more than 3 iterations: max_iter = 1, 2, 3 stop there."""
    dyn, cost, x0 = _box_problem()
    U0 = np.zeros((cost.horizon, 2))
    for n in (1, 2, 3):
        plan = ilqg(dyn, cost, x0, U0, LO, HI, options=ILQGOptions(max_iter=n))
        assert plan.iterations == n and not plan.converged
        assert plan.info.stop_reason == "max_iterations"
        assert len(plan.cost_history) == n + 1
        assert len(plan.info.alpha_history) == len(plan.info.gradient_norm) == n
        assert len(plan.info.expected_improvement) == n
        # one expansion at the start and one per accepted step (the last: the final gains)
        accepted = int(np.sum(np.isfinite(plan.info.alpha_history)))
        assert plan.info.calls.linearize == plan.info.calls.cost_expansion == 1 + accepted
        assert plan.info.calls.backward == n + (accepted > 0)
        assert plan.cost_history[-1] == plan.cost < plan.cost_history[0]
    full = ilqg(dyn, cost, x0, U0, LO, HI)
    assert full.converged and full.iterations > 3


def test_callback_stop_and_records() -> None:
    dyn, cost, x0 = _box_problem()
    records: list[Any] = []

    def stop_at_two(record: Any) -> bool:
        records.append(record)
        return bool(record.iteration == 2)

    problem = OptimalControlProblem(dyn, cost, x0, u_bounds=(LO, HI))
    plan = solve(problem, ILQGOptions(), callback=stop_at_two)
    assert plan.info.stop_reason == "callback" and not plan.converged
    assert plan.iterations == 2 and [r.iteration for r in records] == [1, 2]
    assert [r.cost for r in records] == list(plan.cost_history[1:])
    assert [r.regularization for r in records] == list(plan.info.mu_history)
    assert [r.step for r in records] == list(plan.info.alpha_history)
    assert all(r.accepted for r in records)
    # a callback returning a truthy non-True value does not stop
    again = solve(problem, ILQGOptions(max_iter=2), callback=lambda r: 1)  # type: ignore[arg-type,return-value]
    assert again.info.stop_reason == "max_iterations"
    # the converged iteration is reported to the callback too
    seen: list[Any] = []
    done = solve(problem, ILQGOptions(), callback=seen.append)
    assert done.converged and len(seen) == done.iterations


def test_relative_improvement_and_gradient_stops_at_their_thresholds() -> None:
    dyn, cost, x0 = _box_problem()
    U0 = np.zeros((cost.horizon, 2))
    # tol_fun = 1: any improvement below |J| stops in iteration 1, converged
    plan = ilqg(dyn, cost, x0, U0, LO, HI, options=ILQGOptions(tol_fun=1.0))
    assert (plan.iterations, plan.info.stop_reason, plan.converged) == (
        1, "relative_improvement", True)
    # the gradient test: strict at tol_grad = gnorm_1, with mu < gradient_mu_max
    probe = ilqg(dyn, cost, x0, U0, LO, HI, options=ILQGOptions(max_iter=1, tol_fun=0.0))
    g1 = probe.info.gradient_norm[0]
    at = ilqg(dyn, cost, x0, U0, LO, HI,
              options=ILQGOptions(max_iter=1, tol_fun=0.0, tol_grad=g1, gradient_mu_max=1.0))
    assert at.info.stop_reason == "max_iterations" and not at.converged
    above = ILQGOptions(max_iter=3, tol_fun=0.0, tol_grad=float(np.nextafter(g1, np.inf)),
                        gradient_mu_max=1.0)
    plan = ilqg(dyn, cost, x0, U0, LO, HI, options=above)
    assert (plan.iterations, plan.info.stop_reason, plan.converged) == (1, "gradient", True)
    # mu after iteration 1 is 0 (mu_init = mu_min drops to 0): gradient_mu_max = 0 blocks it
    blocked = ILQGOptions(max_iter=1, tol_fun=0.0, tol_grad=1e9, gradient_mu_max=0.0)
    assert ilqg(dyn, cost, x0, U0, LO, HI, options=blocked).info.stop_reason == "max_iterations"
    # and mu itself must be below gradient_mu_max: mu = 0.25 / 1.6 after one accepted step
    held = ILQGOptions(max_iter=1, tol_fun=0.0, tol_grad=1e9, mu_init=0.25, mu_min=0.0)
    mu1 = 0.25 / 1.6
    stop = ilqg(dyn, cost, x0, U0, LO, HI, options=replace(held, gradient_mu_max=mu1))
    assert stop.info.mu == mu1 and stop.info.stop_reason == "max_iterations"
    go = replace(held, gradient_mu_max=float(np.nextafter(mu1, 1.0)))
    assert ilqg(dyn, cost, x0, U0, LO, HI, options=go).info.stop_reason == "gradient"


def test_start_clips_the_initial_controls_and_defaults_to_zero() -> None:
    dyn, cost, x0 = _box_problem()
    T = cost.horizon
    U0 = 3.0 * np.random.default_rng(1).standard_normal((T, 2))
    plan = ilqg(dyn, cost, x0, U0, LO, HI, options=ILQGOptions(max_iter=1))
    Uc = np.clip(U0, LO, HI)
    assert plan.cost_history[0] == cost.total(_rollout(dyn, x0, Uc), Uc)
    problem = OptimalControlProblem(dyn, cost, x0, u_bounds=(LO, HI))
    zero = solve_ilqg(problem, ILQGOptions(max_iter=1))
    Z = np.zeros((T, 2))
    assert zero.cost_history[0] == cost.total(_rollout(dyn, x0, Z), Z)
    np.testing.assert_array_equal(zero.u_low, LO)
    np.testing.assert_array_equal(zero.u_high, HI)
    bounded = OptimalControlProblem(dyn, cost, x0, x_bounds=(None, 1.0))
    with pytest.raises(ConfigError, match=r"^iLQG takes no state bounds; add them to the cost "
                                          r"\(e\.g\. JointLimitCost\) or plan with AicoOptions$"):
        solve_ilqg(bounded)


class _StepRaising(AffineDynamics):
    """Affine dynamics (no compiled path) whose step raises DivergenceError past |x| > 50."""

    def step(self, x: Any, u: Any) -> FloatArray:
        out = super().step(x, u)
        if np.any(np.abs(out) > 50.0):
            raise DivergenceError("state too large")
        return out


def test_divergence_messages_name_the_iteration() -> None:
    dyn, cost, x0 = random_lq_problem(30)
    U0 = np.zeros((20, 2))
    big = _StepRaising(dyn.A, dyn.B, dyn.c)
    with pytest.raises(DivergenceError,
                       match=r"^iLQG iteration 0 \(initial rollout\): state too large$"):
        ilqg(big, cost, x0, np.full((20, 2), 1e3))
    with pytest.raises(DivergenceError, match=r"^iLQG iteration 0: the initial rollout has "
                                              r"non-finite states or cost; choose other initial "
                                              r"controls$"):
        with np.errstate(over="ignore", invalid="ignore"):
            ilqg(AffineDynamics(1e200 * np.eye(4), dyn.B), cost, x0, U0)


def test_noise_keyword_replaces_the_options_noise_and_sets_the_expected_cost() -> None:
    """ilqg(noise=...) is solve_ilqg with options.noise; expected cost = J + w u^2/2 + const."""
    dyn, cost, x0 = random_lq_problem(9)
    U0 = np.zeros((20, 2))
    noise = NoiseModel(state_cov=0.01 * np.eye(4), control_std=np.array([0.1, 0.2]),
                       control_multiplicative_std=np.array([0.3, 0.5]))
    a = ilqg(dyn, cost, x0, U0, noise=noise, options=ILQGOptions(noise=NoiseModel()))
    b = solve_ilqg(OptimalControlProblem(dyn, cost, x0), ILQGOptions(noise=noise), init=U0)
    np.testing.assert_array_equal(a.u, b.u)
    assert a.info.expected_cost == b.info.expected_cost
    A, B, _ = linearize_trajectory(dyn, a.x, a.u)
    bp = backward_pass(A, B, cost.quadratize(a.x, a.u), a.u, mu=a.info.mu, noise=noise)
    want = a.cost + 0.5 * float(np.sum(bp.noise_weights * a.u**2)) + bp.noise_constant
    assert bp.noise_constant > 0 and np.all(bp.noise_weights > 0)
    assert a.info.expected_cost is not None and a.info.expected_cost > a.cost
    assert a.info.expected_cost == pytest.approx(want, rel=1e-12, abs=0)
    plain = ilqg(dyn, cost, x0, U0)
    assert plain.info.expected_cost is None
    kept = ilqg(dyn, cost, x0, U0, options=ILQGOptions(noise=noise))
    np.testing.assert_array_equal(kept.u, a.u)  # noise=None keeps options.noise


def test_overflow_at_the_first_iteration_returns_zero_gains() -> None:
    """No backward pass succeeds: the plan is the initial rollout with K = 0, free None."""
    dyn, base, x0 = random_lq_problem(8)
    cost = _ShiftedCost(base, 1e14)
    U0 = 0.1 * np.ones((base.horizon, 2))
    plan = ilqg(dyn, cost, x0, U0, options=ILQGOptions(mu_max=1e3))
    assert plan.info.stop_reason == "regularization_overflow" and not plan.converged
    assert plan.iterations == 1 and plan.info.mu_history == () and plan.info.free is None
    assert plan.info.mu > 1e3
    np.testing.assert_array_equal(plan.K, 0.0)
    np.testing.assert_array_equal(plan.u, U0)
    np.testing.assert_array_equal(plan.k, U0)  # u = k + K x with K = 0
    assert plan.info.gains_current is False
    assert plan.cost_history == (plan.cost,)


def test_driver_passes_its_options_and_the_warm_start_to_the_recursion(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Each backward pass gets reg_type, compiled and the previous pass's ``k`` as warm start."""
    from ocskills.control.ilqg import driver

    calls: list[dict[str, Any]] = []
    real = driver.backward_recursion

    def spy(*args: Any, **kwargs: Any) -> Any:
        out = real(*args, **kwargs)
        calls.append({"reg_type": args[7], "k_warm": args[8], "compiled": kwargs["compiled"],
                      "k": out.k, "failed": out.failed_step})
        return out

    monkeypatch.setattr(driver, "backward_recursion", spy)
    dyn, cost, x0 = _box_problem()
    opts = ILQGOptions(max_iter=3, reg_type="state", compiled=False)
    plan = ilqg(dyn, cost, x0, np.zeros((cost.horizon, 2)), LO, HI, options=opts)
    assert len(calls) == plan.info.calls.backward == 4  # 3 iterations and the final gains
    assert all(c["reg_type"] == "state" and c["compiled"] is False for c in calls)
    assert calls[0]["k_warm"] is None
    for before, after in zip(calls[:-1], calls[1:], strict=True):
        assert before["failed"] is None
        assert after["k_warm"] is before["k"]


def test_state_regularization_reaches_the_backward_pass() -> None:
    """One iteration at mu = 0.25, state type: the records equal backward_pass(reg_type="state")."""
    dyn, cost, x0 = _box_problem()
    T = cost.horizon
    U0 = np.clip(np.random.default_rng(7).standard_normal((T, 2)), LO, HI)
    opts = ILQGOptions(max_iter=1, mu_init=0.25, mu_min=0.0, reg_type="state")
    plan = ilqg(dyn, cost, x0, U0, LO, HI, options=opts)
    X0 = _rollout(dyn, x0, U0)
    A, B, _ = linearize_trajectory(dyn, X0, U0)
    model = cost.quadratize(X0, U0)
    state = backward_pass(A, B, model, U0, LO, HI, mu=0.25, reg_type="state")
    control = backward_pass(A, B, model, U0, LO, HI, mu=0.25)
    want, other = -(state.dV[0] + state.dV[1]), -(control.dV[0] + control.dV[1])
    assert abs(want - other) > 1e-6 * abs(want)  # the two types differ here (1.8e-4)
    assert plan.info.expected_improvement[0] == pytest.approx(want, rel=1e-12, abs=0)


class _WrongShapeCost(_ShiftedCost):
    """A cost whose expansion has one state (or control) column too many."""

    def __init__(self, base: QuadraticCost, field: str) -> None:
        super().__init__(base, 0.0)
        self.field = field

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        model = self.base.quadratize(X, U)
        arr = getattr(model, self.field)
        return model._replace(**{self.field: np.concatenate([arr, arr[..., :1]], axis=-1)})


class _JacobianRaising(AffineDynamics):
    """Affine dynamics whose Jacobians raise DivergenceError (as a model's NaN check would)."""

    def jacobians(self, x: Any, u: Any) -> tuple[FloatArray, FloatArray]:
        raise DivergenceError("Jacobians not finite")


def test_expansion_checks_and_messages() -> None:
    dyn, base, x0 = random_lq_problem(8)
    U0 = np.zeros((base.horizon, 2))
    for field, label, want in (("lx", "cost l_x", r"\(21, 4\), got shape \(21, 5\)"),
                               ("lu", "cost l_u", r"\(20, 2\), got shape \(20, 3\)")):
        cost = _WrongShapeCost(base, field)
        with pytest.raises(ShapeError, match=rf"^{label} must have shape {want}$"):
            ilqg(dyn, cost, x0, U0)
    broken = _JacobianRaising(dyn.A, dyn.B, dyn.c)
    with pytest.raises(DivergenceError, match=r"^iLQG iteration 0: Jacobians not finite$"):
        ilqg(broken, base, x0, U0)


def test_overflow_needs_mu_above_mu_max() -> None:
    """f = 2 from mu = 1: mu = 2 = mu_max is still tried, 8 > mu_max overflows (exact floats)."""
    dyn, base, x0 = random_lq_problem(8)
    cost = _ShiftedCost(base, 1e14)
    opts = ILQGOptions(mu_init=1.0, mu_min=0.0, mu_max=2.0, mu_factor=2.0)
    plan = ilqg(dyn, cost, x0, np.zeros((base.horizon, 2)), options=opts)
    assert plan.info.stop_reason == "regularization_overflow"
    assert plan.info.calls.backward == 2 and plan.info.mu == 8.0  # tried mu = 1 and mu = 2


def test_default_options_and_the_noise_checked_for_the_problem() -> None:
    dyn, cost, x0 = random_lq_problem(9)
    problem = OptimalControlProblem(dyn, cost, x0)
    default = solve_ilqg(problem)
    np.testing.assert_array_equal(default.u, solve_ilqg(problem, ILQGOptions()).u)
    assert default.converged and default.info.gains_current is True
    wrong = ILQGOptions(noise=NoiseModel(control_std=np.ones(3)))
    with pytest.raises(ShapeError, match=r"^control_std must have shape \(2,\), got shape \(3,\)$"):
        solve_ilqg(problem, wrong)


class _TurnsConcave(_ShiftedCost):
    """The true expansion for the first ``good`` calls, then ``l_uu`` lowered by 1e14."""

    def __init__(self, base: QuadraticCost, good: int) -> None:
        super().__init__(base, 0.0)
        self.good = good

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        self.good -= 1
        self.shift = 0.0 if self.good >= 0 else 1e14
        return super().quadratize(X, U)


def test_overflow_after_an_accepted_step_keeps_its_gains() -> None:
    """Iteration 1 accepted, iteration 2's passes all fail: no further expansion, gains kept."""
    dyn, base, x0 = random_lq_problem(8)
    opts = ILQGOptions(mu_max=1e-3, tol_fun=0.0, tol_grad=0.0)
    records: list[Any] = []
    problem = OptimalControlProblem(dyn, _TurnsConcave(base, 1), x0)
    plan = solve_ilqg(problem, opts, callback=records.append)
    assert plan.info.stop_reason == "regularization_overflow" and plan.iterations == 2
    assert plan.info.calls.linearize == plan.info.calls.cost_expansion == 2
    assert np.isfinite(plan.info.alpha_history[0]) and len(plan.info.mu_history) == 1
    # mu: 1e-6 accepted -> 0 (at mu_min), then raised from delta = 1/f until above 1e-3
    mu, dmu = lower_regularization(opts.mu_init, 1.0, opts)
    n = 0
    while mu <= opts.mu_max:
        mu, dmu = raise_regularization(mu, dmu, opts)
        n += 1
    assert plan.info.mu == mu and plan.info.calls.backward == 1 + n
    # the overflowing iteration's record: its cost (unchanged), the overflowing mu, no step
    last = records[-1]
    assert [r.iteration for r in records] == [1, 2] and last.accepted is False
    assert last.cost == plan.cost == records[0].cost and last.regularization == mu
    assert np.isnan(last.step) and isinstance(last.step, float)
    assert last.timings.backward > 0 and last.timings.linearize > 0
    assert np.any(plan.K != 0.0)  # the gains of iteration 1's pass, at the previous trajectory
    assert plan.info.gains_current is False
    np.testing.assert_allclose(plan.k + np.einsum("tij,tj->ti", plan.K, plan.x[:-1]), plan.u,
                               rtol=0.0, atol=1e-12)  # the law still gives the nominal controls


def test_relative_improvement_includes_the_noise_penalty() -> None:
    """With multiplicative noise the stop compares J + 1/2 sum w u^2 before and after the step.

    Seed 9, u_0 = 0.3: the threshold ``tol_fun`` at the ratio computed here from
    ``backward_pass`` (1 +- 1e-9 relative) stops, or not, in iteration 1.
    """
    dyn, cost, x0 = random_lq_problem(9)
    T = cost.horizon
    U0 = np.full((T, 2), 0.3)
    noise = NoiseModel(control_multiplicative_std=np.array([0.5, 0.8]))
    base = ILQGOptions(max_iter=1, tol_fun=0.0, tol_grad=0.0, noise=noise)
    step = ilqg(dyn, cost, x0, U0, options=base)
    X0 = _rollout(dyn, x0, U0)
    A, B, _ = linearize_trajectory(dyn, X0, U0)
    w = backward_pass(A, B, cost.quadratize(X0, U0), U0, mu=base.mu_init, noise=noise)
    w_t = w.noise_weights
    J_old = cost.total(X0, U0) + 0.5 * float(np.sum(w_t * U0**2))
    J_new = step.cost + 0.5 * float(np.sum(w_t * step.u**2))
    ratio = (J_old - J_new) / abs(J_old)
    assert 0 < ratio < 1 and float(np.sum(w_t * U0**2)) > 1e-3 * (J_old - J_new)
    stop = ilqg(dyn, cost, x0, U0, options=replace(base, tol_fun=ratio * (1 + 1e-9)))
    assert stop.info.stop_reason == "relative_improvement"
    go = ilqg(dyn, cost, x0, U0, options=replace(base, tol_fun=ratio * (1 - 1e-9)))
    assert go.info.stop_reason == "max_iterations"


class _Uphill(_ShiftedCost):
    """A cost whose expansion has the gradient's sign flipped: every step goes uphill."""

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        model = self.base.quadratize(X, U)
        return model._replace(lx=-model.lx, lu=-model.lu)


def test_rejected_steps_raise_mu_until_overflow_stops() -> None:
    """Every line search fails: mu rises by the schedule each iteration, the stop is overflow."""
    dyn, base, x0 = random_lq_problem(8)
    opts = ILQGOptions(mu_max=1e-2, max_iter=50)
    seen: list[Any] = []
    problem = OptimalControlProblem(dyn, _Uphill(base, 0.0), x0)
    plan = solve_ilqg(problem, opts, callback=seen.append)
    mu, dmu, n = opts.mu_init, 1.0, 0
    while mu <= opts.mu_max:
        mu, dmu = raise_regularization(mu, dmu, opts)
        n += 1
    assert plan.info.stop_reason == "regularization_overflow" and not plan.converged
    assert plan.iterations == len(seen) == n < opts.max_iter
    assert all(np.isnan(a) for a in plan.info.alpha_history) and plan.info.mu == mu
    assert not any(r.accepted for r in seen)
    assert plan.cost_history == (plan.cost,) * (n + 1)


def test_final_expansion_and_final_pass() -> None:
    dyn, base, x0 = random_lq_problem(8)
    U0 = np.zeros((base.horizon, 2))
    opts = ILQGOptions(max_iter=1, tol_fun=0.0, tol_grad=0.0)
    # the final expansion names the last iteration
    from test_ilqg import _NaNCost

    with pytest.raises(DivergenceError, match=r"^iLQG iteration 1: the cost derivatives along "
                                              r"the trajectory are not finite$"):
        ilqg(dyn, _NaNCost(base, calls=1), x0, U0, options=opts)
    # the final pass fails at every mu: the plan keeps iteration 1's gains and free set
    kept = ilqg(dyn, _TurnsConcave(base, 1), x0, U0, LO, HI, options=replace(opts, mu_max=1.0))
    first = ilqg(dyn, base, x0, U0, LO, HI, options=replace(opts, max_iter=1))
    assert kept.info.free is not None and np.any(kept.K != 0.0)
    X0 = _rollout(dyn, x0, U0)
    A, B, _ = linearize_trajectory(dyn, X0, U0)
    bp1 = backward_pass(A, B, base.quadratize(X0, U0), U0, LO, HI, mu=opts.mu_init)
    np.testing.assert_array_equal(kept.K, bp1.K)
    np.testing.assert_array_equal(kept.info.free, bp1.free)
    np.testing.assert_array_equal(kept.u, first.u)
    assert kept.info.mu > 1.0
