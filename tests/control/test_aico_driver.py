"""AICO's driver (``solve_aico``, ``aico``, ``_plain_iterations``, ``_info``) on LQ problems.

Written against the survivors of the mutation run of ``control/aico/driver.py``
(``docs/mutation/control_aico.md``): the default options, every keyword of :func:`aico` passed
through, the three initial-trajectory forms, Algorithm 2's first sweep (``o_hat = o``) and the
blend of a warm start's controller, the ``AicoInfo`` record against hand counts, and the
messages that name the argument or the iteration. Deterministic (no random draws); tolerances
next to each check.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from ocskills.control.aico import driver
from ocskills.control.aico.driver import aico, solve_aico
from ocskills.control.aico.guard import Iterate
from ocskills.control.aico.info import GuardInfo
from ocskills.control.aico.options import AicoOptions
from ocskills.control.aico.sweep import limit_terms
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.control.info import PhaseTimer
from ocskills.control.problem import OptimalControlProblem
from ocskills.core.exceptions import DivergenceError, ShapeError
from ocskills.core.types import FloatArray

T = 20
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
X0 = np.array([0.5, -0.2])


def _cost() -> QuadraticCost:
    Q = np.zeros((T + 1, 2, 2))
    Q[T // 2] = np.diag([1e2, 0.0])
    Q[T] = np.diag([1e3, 1e2])
    return QuadraticCost(Q, 1e-2 * np.eye(1), T, x_ref=np.array([1.0, 0.0]))


def _problem(**kwargs: Any) -> OptimalControlProblem:
    return OptimalControlProblem(LinearDynamics(A, B), _cost(), X0, **kwargs)


def _same_plan(a: Any, b: Any) -> None:
    for name in ("x", "u", "K", "k"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.cost_history == b.cost_history and a.iterations == b.iterations


def test_default_options_are_the_aico_options_defaults() -> None:
    """``options=None`` is ``AicoOptions()``: the same plan bit for bit (deterministic)."""
    _same_plan(solve_aico(_problem()), solve_aico(_problem(), AicoOptions()))


def _options_of(monkeypatch: pytest.MonkeyPatch, **kwargs: Any) -> tuple[Any, AicoOptions, Any]:
    seen: dict[str, Any] = {}

    def spy(problem: Any, options: AicoOptions, init: Any) -> None:
        seen.update(problem=problem, options=options, init=init)

    monkeypatch.setattr(driver, "solve_aico", spy)
    aico(LinearDynamics(A, B), _cost(), X0, **kwargs)
    return seen["problem"], seen["options"], seen["init"]


def _fields(options: AicoOptions) -> dict[str, Any]:
    return {f.name: getattr(options, f.name) for f in dataclasses.fields(options)}


def test_aico_defaults_are_the_options_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every default of :func:`aico`'s keywords is the ``AicoOptions`` field's default."""
    problem, options, init = _options_of(monkeypatch)
    assert _fields(options) == _fields(AicoOptions()) and init is None
    assert np.all(np.isinf(problem.u_low)) and np.all(np.isinf(problem.x_high))


def test_aico_passes_every_setting_through(monkeypatch: pytest.MonkeyPatch) -> None:
    """Non-default values of every keyword reach the problem and ``AicoOptions`` unchanged."""
    settings: dict[str, Any] = dict(
        eta=0.5, max_iter=7, tol=1e-3, simulate="nonlinear", process_noise=1e-4,
        torque_limit_weight=5.0, state_limit_weight=6.0, prior_precision=1e8,
        compute_beliefs=False, guard="always", proximal_weight=2.0)
    problem, options, _ = _options_of(monkeypatch, u_low=-1.0, u_high=2.0, x_low=[-3.0, -4.0],
                                      x_high=[3.0, 5.0], control_noise_std=[0.1], **settings)
    got = _fields(options)
    assert {key: got[key] for key in settings} == settings
    np.testing.assert_array_equal(got["control_noise_std"], [0.1])
    np.testing.assert_array_equal(np.r_[problem.u_low, problem.u_high], [-1.0, 2.0])
    np.testing.assert_array_equal(np.r_[problem.x_low, problem.x_high], [-3, -4, 3, 5])


def test_the_three_initial_trajectory_forms_of_aico() -> None:
    """``X_init`` alone pairs with zero controls, ``U_init`` alone with ``x0`` held; the first
    state is replaced by ``x0``. Seen in ``cost_history[0]``, the cost of the initial
    trajectory (exact: the same sum)."""
    cost = _cost()
    X = np.linspace([0.0, 0.0], [1.0, 0.0], T + 1)
    U = np.full((T, 1), 0.3)
    Xs = X.copy()
    Xs[0] = X0
    held = np.repeat(X0[None], T + 1, axis=0)
    dyn = LinearDynamics(A, B)
    cases: list[tuple[dict[str, Any], np.ndarray, np.ndarray]] = [
        ({"X_init": X}, Xs, np.zeros((T, 1))), ({"U_init": U}, held, U),
        ({"X_init": X, "U_init": U}, Xs, U), ({}, held, np.zeros((T, 1)))]
    for kwargs, X_start, U_start in cases:
        plan = aico(dyn, cost, X0, max_iter=1, **kwargs)
        assert plan.cost_history[0] == cost.total(X_start, U_start), kwargs


@pytest.mark.parametrize("eta", [0.5, 1.0])
def test_the_first_sweep_sets_the_controller(eta: float) -> None:
    """Algorithm 2, ``k = 0``: ``o_hat = o``, ``O_hat = O`` whatever ``eta`` (no blend with the
    zero controller). One sweep from the same trajectory: equal bit for bit."""
    ref = solve_aico(_problem(), AicoOptions(max_iter=1))
    plan = solve_aico(_problem(), AicoOptions(max_iter=1, eta=eta))
    assert np.abs(ref.K).max() > 1.0
    np.testing.assert_array_equal(plan.K, ref.K)
    np.testing.assert_array_equal(plan.k, ref.k)
    # the plan's cost is L of its own trajectory (the last entry, not the initial one)
    assert plan.cost == plan.cost_history[-1] == _cost().total(plan.x, plan.u)
    assert plan.cost < plan.cost_history[0]


def test_a_warm_start_blends_with_the_plans_controller() -> None:
    """From a plan, the first sweep is blended: ``o_hat = (1 - eta) k + eta o`` (module
    docstring). On an LQ problem every sweep gives the LQR controller (1e-9 relative to the
    largest gain), so with ``eta = 0.5`` from a plan with ``K = 0``, ``k = 1`` the result is
    half of it plus 0.5. From a converged plan the convergence test applies at once."""
    lqr = solve_aico(_problem(), AicoOptions(max_iter=1))
    warm = dataclasses.replace(lqr, K=np.zeros_like(lqr.K), k=np.ones_like(lqr.k))
    plan = solve_aico(_problem(), AicoOptions(max_iter=1, eta=0.5), init=warm)
    scale = np.abs(lqr.K).max()
    np.testing.assert_allclose(plan.K, 0.5 * lqr.K, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(plan.k, 0.5 + 0.5 * lqr.k, rtol=0, atol=1e-9 * scale)
    converged = solve_aico(_problem(), init=solve_aico(_problem()))
    assert converged.converged and converged.iterations == 1
    assert converged.info.stop_reason == "relative_change"


def test_info_counts_the_steps_with_a_control_beyond_its_limit() -> None:
    """``u_limit_active``: steps with some ``u < u_low`` or ``u > u_high`` (a control *at* its
    bound is not beyond it); the other fields against hand computations (exact or 1e-12)."""
    problem = OptimalControlProblem(LinearDynamics(A, np.eye(2)), QuadraticCost(
        np.eye(2), np.eye(2), 5), np.zeros(2), u_bounds=(-1.0, 1.0))
    limits = limit_terms(problem.u_low, problem.u_high, 1e4, problem.x_low, problem.x_high,
                         1e4, 2, 2)
    U = np.array([[1.0, 0.0], [1.5, 0.0], [0.0, -1.0], [0.0, -1.2], [2.0, -2.0]])
    X: FloatArray = np.asarray(np.arange(12.0).reshape(6, 2) / 10.0, dtype=np.float64)
    Q = np.zeros((5, 2, 2))
    state = Iterate(X, U, np.zeros((5, 2)), np.zeros((5, 2, 2)), 0.0, None, Q)
    opts = AicoOptions(simulate="nonlinear", eta=0.25)
    guard = GuardInfo(mode="off")
    info = driver._info(problem, limits, state, "callback", PhaseTimer(), opts, guard)
    assert info.u_limit_active == 3
    assert (info.simulate, info.eta, info.stop_reason, info.guard) == (
        "nonlinear", 0.25, "callback", guard)
    defect = np.abs(X[:-1] @ A.T + U - X[1:]).max()
    assert info.dynamics_defect == pytest.approx(defect, rel=1e-12)
    assert info.task_cost == problem.cost.total(X, U)
    assert info.penalty == limits.penalty(X, U) > 0.0 and info.process_noise is Q


def test_a_lower_state_limit_alone_keeps_the_state_above() -> None:
    """``x_low`` without ``x_high`` is a joint limit: the reach to ``x = 1`` is mirrored to
    ``x0 = -0.5 -> -1`` with ``x >= -1.02`` (free, the optimum undershoots below -1.04; with
    the limit at weight 1e6 it stays within the penalty's 1e-3)."""
    Q = np.zeros((T + 1, 2, 2))
    Q[T // 2] = np.diag([1e3, 0.0])
    Q[T] = np.diag([1e3, 1e3])
    cost = QuadraticCost(Q, 1e-3 * np.eye(1), T, x_ref=np.array([-1.0, 0.0]))
    dyn = LinearDynamics(A, B)
    free = aico(dyn, cost, np.zeros(2), process_noise=0.0)
    assert free.x[:, 0].min() < -1.04
    plan = aico(dyn, cost, np.zeros(2), x_low=[-1.02, -np.inf], state_limit_weight=1e6,
                process_noise=0.0)
    assert plan.converged and plan.x[:, 0].min() >= -1.02 - 1e-3


def test_control_noise_of_the_wrong_size_is_named() -> None:
    with pytest.raises(ShapeError,
                       match=r"^control_noise_std must have shape \(1,\), got shape \(2,\)$"):
        solve_aico(_problem(), AicoOptions(control_noise_std=[0.1, 0.2]))


class _NanAwayCost(QuadraticCost):
    """Finite at the initial trajectory (x = x0 held), NaN once a state passes 0.7."""

    def total(self, X: Any, U: Any) -> float:
        return np.nan if np.abs(X).max() > 0.7 else super().total(X, U)


def test_a_non_finite_cost_names_its_iteration() -> None:
    """The first sweep (iteration 0) reaches ``x ~ 1``, where the cost is NaN."""
    cost = _NanAwayCost(np.eye(2), 1e-2 * np.eye(1), T, x_ref=np.array([1.0, 0.0]))
    with pytest.raises(DivergenceError,
                       match=r"^AICO intrinsic cost became non-finite in iteration 0$"):
        aico(LinearDynamics(A, B), cost, X0)
