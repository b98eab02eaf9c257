"""solve(problem, options): Riccati, iLQG and AICO on one problem, warm starts, callbacks, info."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from ilqg_lq_problems import random_lq_problem

from ocskills.control import (
    AicoInfo,
    AicoOptions,
    GuardInfo,
    ILQGInfo,
    ILQGOptions,
    IterationRecord,
    OptimalControlProblem,
    PhaseTimings,
    Plan,
    RiccatiInfo,
    RiccatiOptions,
    aico,
    ilqg,
    solve,
)
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.driver import lower_regularization, raise_regularization
from ocskills.control.lq.riccati import solve_lq
from ocskills.core.exceptions import ConfigError, DivergenceError

LQ_CASES = [(0, False), (1, True), (2, True)]
OPTIONS: dict[str, RiccatiOptions | ILQGOptions | AicoOptions] = {
    "riccati": RiccatiOptions(), "ilqg": ILQGOptions(), "aico": AicoOptions(process_noise=0.0)}
INFO_TYPES = {"riccati": RiccatiInfo, "ilqg": ILQGInfo, "aico": AicoInfo}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def _lq(seed: int, unstable: bool) -> tuple[OptimalControlProblem, Plan[Any]]:
    """A random LQ problem (T = 20) and its Riccati solution at the zero nominal."""
    dyn, cost, x0 = random_lq_problem(seed, unstable=unstable)
    T = cost.horizon
    X0, U0 = np.zeros((T + 1, dyn.n_x)), np.zeros((T, dyn.n_u))
    ref = solve_lq(linearize_trajectory(dyn, X0, U0), cost.quadratize(X0, U0), x0, X0, U0)
    return OptimalControlProblem(dyn, cost, x0), ref


@pytest.mark.parametrize(("seed", "unstable"), LQ_CASES)
@pytest.mark.parametrize("solver", sorted(OPTIONS))
def test_solve_on_an_lq_problem_equals_riccati(seed: int, unstable: bool, solver: str) -> None:
    problem, ref = _lq(seed, unstable)
    plan = solve(problem, OPTIONS[solver])
    assert isinstance(plan.info, INFO_TYPES[solver]) and plan.converged
    tol = 1e-12  # relative: Newton / one sweep / one Riccati pass on a quadratic, round-off
    assert _rel(plan.K, ref.K) < tol and _rel(plan.k, ref.k) < tol
    assert _rel(plan.x, ref.x) < tol and _rel(plan.u, ref.u) < tol
    assert abs(plan.cost - ref.cost) < tol * abs(ref.cost)
    assert plan.iterations <= 2  # iLQG: a Newton step and the confirming one; AICO likewise


@pytest.mark.parametrize(("seed", "unstable"), LQ_CASES)
@pytest.mark.parametrize("solver", sorted(OPTIONS))
def test_warm_start_from_the_optimum_converges_in_one_iteration(seed: int, unstable: bool,
                                                                 solver: str) -> None:
    problem, ref = _lq(seed, unstable)
    plan = solve(problem, OPTIONS[solver], init=ref)
    assert plan.converged and plan.iterations == 1
    # the trajectory stays at the optimum to round-off; iLQG's gains may come from a backward
    # pass with mu = mu_init = 1e-6 when the step at the optimum is rejected: 1e-5 relative
    assert _rel(plan.x, ref.x) < 1e-12
    assert _rel(plan.K, ref.K) < (1e-5 if solver == "ilqg" else 1e-12)


def test_warm_start_forms_for_ilqg_and_aico() -> None:
    """init=U, init=(X, U) and the keyword functions give the same plans (bitwise)."""
    dyn, cost, x0 = random_lq_problem(3, unstable=True)
    T = cost.horizon
    problem = OptimalControlProblem(dyn, cost, x0, u_bounds=(-0.4, 0.4))
    U = np.random.default_rng(3).uniform(-0.4, 0.4, (T, dyn.n_u))
    X = np.random.default_rng(4).standard_normal((T + 1, dyn.n_x))
    a = solve(problem, ILQGOptions(), init=U)
    b = ilqg(dyn, cost, x0, U, -0.4, 0.4)
    c = solve(problem, ILQGOptions(), init=(X, U))  # iLQG rolls out U; X is not used
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.K, c.K)
    opts = AicoOptions(eta=0.8, max_iter=30)
    d = solve(problem, opts, init=(X, U))
    e = aico(dyn, cost, x0, X_init=X, U_init=U, u_low=-0.4, u_high=0.4, eta=0.8, max_iter=30)
    np.testing.assert_array_equal(d.x, e.x)
    np.testing.assert_array_equal(d.K, e.K)
    assert d.cost_history == e.cost_history


#: iLQG on the reference path: at the optimum of :func:`_box_problem` (``k ~ 1e-17``) the last
#: line search accepts or rejects on round-off (the compiled path accepts it), and the tests
#: below pin the rejection and the gradient stop that follows
ILQG_REFERENCE = ILQGOptions(compiled=False)


def _box_problem() -> OptimalControlProblem:
    """Unstable LQ problem with |u| <= 0.3: iLQG 7 iterations (one step rejected on the
    reference path), AICO 8 sweeps, guarded AICO 8 sweeps (one rejected)."""
    dyn, cost, x0 = random_lq_problem(2, unstable=True)
    return OptimalControlProblem(dyn, cost, x0, u_bounds=(-0.3, 0.3))


@pytest.mark.parametrize(("options", "rejections"),
                         [(ILQG_REFERENCE, True), (AicoOptions(), False),
                          (AicoOptions(guard="always"), True)], ids=["ilqg", "aico", "guard"])
def test_callback_sees_every_iteration(options: Any, rejections: bool) -> None:
    problem = _box_problem()
    records: list[IterationRecord] = []
    plan = solve(problem, options, callback=records.append)
    assert plan.converged and plan.iterations >= 3  # the limits make it iterate
    assert [r.iteration for r in records] == list(range(1, plan.iterations + 1))
    # iLQG's history has an entry per iteration, AICO's per accepted sweep: same numbers
    costs = [r.cost for r in records if r.accepted or isinstance(options, ILQGOptions)]
    assert costs == list(plan.cost_history[1:])
    assert (not all(r.accepted for r in records)) == rejections  # rejected ones reported too
    assert all(isinstance(r.timings, PhaseTimings) and r.timings.total > 0 for r in records)
    # the per-iteration timings add up to at most the solve's total (which adds set-up work)
    assert sum(r.timings.total for r in records) <= plan.info.timings.total + 1e-12
    if isinstance(options, ILQGOptions):
        assert [r.regularization for r in records] == list(plan.info.mu_history)
        np.testing.assert_array_equal([r.step for r in records], plan.info.alpha_history)
    else:
        assert all(r.step == options.eta for r in records)
        lams = [r.regularization for r in records]
        assert lams[0] == (options.proximal_weight if options.guard == "always" else 0.0)
        assert (max(lams) > 0.0) == (options.guard == "always")


@pytest.mark.parametrize("options", [ILQGOptions(), AicoOptions(),
                                     AicoOptions(guard="always")], ids=["ilqg", "aico", "guard"])
def test_callback_stops_the_planner(options: Any) -> None:
    problem = _box_problem()
    full = solve(problem, options)
    seen: list[int] = []

    def stop_after_two(record: IterationRecord) -> bool:
        seen.append(record.iteration)
        return record.iteration == 2

    plan = solve(problem, options, callback=stop_after_two)
    assert seen == [1, 2] and plan.iterations == 2 and full.iterations > 2
    assert not plan.converged and plan.info.stop_reason == "callback"
    # the same first two iterations
    assert plan.cost_history == full.cost_history[:len(plan.cost_history)]


def test_riccati_calls_the_callback_once_and_reports_noise() -> None:
    problem, ref = _lq(0, False)
    records: list[IterationRecord] = []
    W = 0.01 * np.eye(problem.n_x)
    plan = solve(problem, RiccatiOptions(process_noise=W), callback=records.append)
    assert len(records) == 1 and records[0].cost == plan.cost
    assert plan.info.stop_reason == "solved"
    assert plan.info.expected_cost is not None and plan.info.expected_cost > plan.cost
    assert abs(plan.info.optimal_cost - plan.cost) < 1e-12 * abs(plan.cost)  # round-off


def test_info_records_are_typed_and_complete() -> None:
    problem = _box_problem()
    ilqg_plan = solve(problem, ILQG_REFERENCE)
    info = ilqg_plan.info
    n = ilqg_plan.iterations
    assert isinstance(info, ILQGInfo) and info.stop_reason == "gradient"
    assert len(info.mu_history) == len(info.alpha_history) == len(info.gradient_norm) == n
    assert len(info.expected_improvement) == n and info.expected_cost is None
    assert info.free is not None and info.free.shape == ilqg_plan.u.shape
    assert all(c >= n for c in info.calls) and all(s > 0 for s in info.timings)
    aico_plan = solve(problem, AicoOptions(guard="on_failure"))
    ai = aico_plan.info
    assert isinstance(ai, AicoInfo) and ai.stop_reason == "relative_change"
    assert ai.guard == GuardInfo(mode="on_failure")  # it did not need to restart
    assert abs(ai.task_cost + ai.penalty - aico_plan.cost) < 1e-12 * aico_plan.cost
    assert ai.u_limit_active > 0 and ai.sweep is not None and ai.dynamics_defect < 1e-9
    assert ai.process_noise.shape == (problem.T, problem.n_x, problem.n_x)
    assert tuple(ai.calls) == (aico_plan.iterations,) * 4


def test_gradient_threshold_is_an_option() -> None:
    """gradient_mu_max (Tassa's ``lambda < 1e-5``) gates the small-gradient stop."""
    problem = _box_problem()
    assert solve(problem, ILQG_REFERENCE).info.stop_reason == "gradient"
    never = solve(problem, ILQGOptions(gradient_mu_max=0.0, compiled=False))
    assert never.info.stop_reason != "gradient"


def test_regularization_schedule() -> None:
    """Tassa's schedule, f = 1.6: raise max(delta f, f), lower min(delta / f, 1 / f); exact."""
    opts = ILQGOptions(mu_min=1e-6, mu_factor=1.6)
    mu, dmu = raise_regularization(1e-3, 1.0, opts)
    assert (mu, dmu) == (1e-3 * 1.6, 1.6)
    mu, dmu = raise_regularization(mu, dmu, opts)
    assert dmu == 1.6 * 1.6 and mu == 1e-3 * 1.6 * dmu
    assert raise_regularization(0.0, 1.0, opts) == (1e-6, 1.6)  # never below mu_min
    mu, dmu = lower_regularization(1e-3, 1.6 * 1.6, opts)
    assert (mu, dmu) == (1e-3 / 1.6, 1 / 1.6)
    assert lower_regularization(1e-6, 1.0, opts) == (0.0, 1 / 1.6)  # at mu_min: drop to 0


def test_solve_rejects_unknown_options_and_problems() -> None:
    problem = _box_problem()
    with pytest.raises(ConfigError, match="RiccatiOptions, ILQGOptions, AicoOptions"):
        solve(problem, {"max_iter": 3})  # type: ignore[call-overload]
    with pytest.raises(ConfigError, match="OptimalControlProblem"):
        solve("problem", ILQGOptions())  # type: ignore[call-overload]
    with pytest.raises(ConfigError, match="no bounds"):
        solve(problem, RiccatiOptions())
    limited = OptimalControlProblem(problem.dynamics, problem.cost, problem.x0,
                                    x_bounds=(-1.0, 1.0))
    with pytest.raises(ConfigError, match="state bounds"):
        solve(limited, ILQGOptions())
    with pytest.raises(ConfigError, match="a pair"):
        solve(problem, ILQGOptions(), init=(np.zeros(3),))  # type: ignore[arg-type]


def test_aico_divergence_threshold_is_an_option() -> None:
    """AicoOptions.max_state bounds the simulated mode: a tiny one turns the plan into an error."""
    problem = _box_problem()
    assert solve(problem, AicoOptions()).converged
    with pytest.raises(DivergenceError, match="exceeds 1e-03"):
        solve(problem, AicoOptions(max_state=1e-3))
    with pytest.raises(DivergenceError, match="exceeds 1e-03"):
        solve(problem, AicoOptions(max_state=1e-3, simulate="nonlinear"))
