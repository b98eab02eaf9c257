"""One AICO iteration (Algorithm 2): blending, noise, settings and its divergence errors.

On an LQ problem every sweep returns the same (exact) controller, so the learning rate is
seen only against a controller that differs from it: the iteration is called on an iterate
with a made-up ``(o, O)``. Seed 2 of ``random_lq_problem``; tolerances 1e-12 relative
(the same operations in the same order) unless stated.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

from ocskills.control.aico.driver import aico
from ocskills.control.aico.guard import Iterate
from ocskills.control.aico.iteration import AicoIteration
from ocskills.control.aico.options import AicoOptions
from ocskills.control.aico.sweep import limit_terms, process_noise_covariance
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linear_dynamics import LinearDynamics, random_lq_problem
from ocskills.control.info import PhaseTimer
from ocskills.control.problem import OptimalControlProblem
from ocskills.core.exceptions import DivergenceError


def make_step(eta: float = 0.5, std: np.ndarray | None = None, cost: Any = None,
              **options: Any) -> tuple[AicoIteration, Iterate]:
    d, c, x0 = random_lq_problem(2, T=6)
    problem = OptimalControlProblem(d, cost or c, x0)
    opts = AicoOptions(eta=eta, **options)
    limits = limit_terms(None, None, 1.0, None, None, 1.0, 2, 4)
    Q0 = process_noise_covariance(opts.process_noise, 6, 4)
    var = None if std is None else std**2
    step = AicoIteration(problem, opts, limits, Q0, var, PhaseTimer())
    X = np.repeat(x0[None], 7, axis=0)
    start = step.initial(X, np.zeros((6, 2)))
    rng = np.random.default_rng(2)
    made_up = start._replace(o=rng.standard_normal((6, 2)), O=rng.standard_normal((6, 2, 4)))
    return step, made_up


def test_learning_rate_blends_the_controller() -> None:
    """``o_hat = (1 - eta) o_hat + eta o`` after the first iteration; the first sets ``o``."""
    step, state = make_step(eta=0.25)
    new = step(state, False, 0.0, 1)
    assert new.sweep is not None
    np.testing.assert_allclose(new.o, 0.75 * state.o + 0.25 * new.sweep.o, rtol=1e-12)
    np.testing.assert_allclose(new.O, 0.75 * state.O + 0.25 * new.sweep.O, rtol=1e-12)
    first = step(state, True, 0.0, 0)
    assert first.sweep is not None
    np.testing.assert_array_equal(first.o, first.sweep.o)
    np.testing.assert_array_equal(first.O, first.sweep.O)
    # the mode is the rollout of the blended law on the linear model
    U = new.o + np.einsum("tux,tx->tu", new.O, new.X[:-1])
    np.testing.assert_allclose(new.U, U, rtol=1e-12, atol=1e-12 * np.abs(U).max())
    assert new.L == pytest.approx(step.intrinsic(new.X, new.U), rel=1e-15)


def test_control_noise_adds_b_sigma_b_transpose_to_q() -> None:
    std = np.array([0.3, 0.1])
    step, state = make_step(std=std, process_noise=1e-3)
    new = step(state, True, 0.0, 0)
    B = step.problem.dynamics.B  # type: ignore[attr-defined]
    expected = 1e-3 * np.eye(4) + B @ np.diag(std**2) @ B.T
    np.testing.assert_allclose(new.Q, np.broadcast_to(expected, (6, 4, 4)), rtol=1e-12)
    plain = make_step(process_noise=1e-3)[0](state, True, 0.0, 0)
    np.testing.assert_array_equal(plain.Q, process_noise_covariance(1e-3, 6, 4))


def test_proximal_weight_damps_the_step() -> None:
    """``lam > 0`` adds ``lam |u - u_hat|^2`` (``u_hat = 0`` here): smaller controls."""
    step, state = make_step()
    free, damped = step(state, True, 0.0, 0), step(state, True, 1e6, 0)
    assert np.abs(damped.U).max() < 1e-4 * np.abs(free.U).max()


def test_settings_reach_the_sweep_and_the_rollout() -> None:
    dyn, cost, x0 = random_lq_problem(2, T=6)
    plan = aico(dyn, cost, x0, prior_precision=5.0)
    assert plan.info.sweep is not None and plan.info.sweep.S is not None
    np.testing.assert_array_equal(plan.info.sweep.S[0], 5.0 * np.eye(4))
    plan = aico(dyn, cost, x0, compute_beliefs=False)
    assert plan.info.sweep is not None and plan.info.sweep.S is None
    problem = OptimalControlProblem(dyn, cost, x0)
    with pytest.raises(DivergenceError, match=re.escape("exceeds 1e-03; try")):
        from ocskills.control.aico.driver import solve_aico

        solve_aico(problem, AicoOptions(max_state=1e-3))


class NanGradient(QuadraticCost):
    """A quadratic cost whose state gradient is NaN (the task messages become NaN)."""

    def quadratize(self, X: Any, U: Any) -> QuadraticModel:
        qm = super().quadratize(X, U)
        return qm._replace(lx=np.full_like(qm.lx, np.nan))


class InfiniteCost(QuadraticCost):
    def total(self, X: Any, U: Any) -> float:
        return float("inf")


def test_non_finite_messages_and_cost_name_the_iteration() -> None:
    step, state = make_step(cost=NanGradient(np.eye(4), np.eye(2), 6))
    with pytest.raises(DivergenceError, match="^" + re.escape(
            "AICO messages became non-finite in iteration 3; the cost or dynamics produce an "
            "ill-posed local problem") + "$"):
        step(state, True, 0.0, 3)
    step, state = make_step(cost=InfiniteCost(np.eye(4), np.eye(2), 6))
    with pytest.raises(DivergenceError, match="^" + re.escape(
            "AICO intrinsic cost became non-finite in iteration 4") + "$"):
        step(state, True, 0.0, 4)


def test_initial_iterate_has_a_zero_controller_and_the_process_noise() -> None:
    step, _ = make_step(process_noise=1e-3)
    X, U = np.ones((7, 4)), np.ones((6, 2))
    start = step.initial(X, U)
    np.testing.assert_array_equal(start.o, np.zeros((6, 2)))
    np.testing.assert_array_equal(start.O, np.zeros((6, 2, 4)))
    np.testing.assert_array_equal(start.Q, process_noise_covariance(1e-3, 6, 4))
    assert start.sweep is None and start.L == step.intrinsic(X, U)


class Quadratic(LinearDynamics):
    """``x' = A x + B u + 0.1 x^2`` (elementwise) with the linear part's Jacobians."""

    def step(self, x: Any, u: Any) -> np.ndarray:
        return super().step(x, u) + 0.1 * np.asarray(x) ** 2


def test_simulate_option_picks_the_model_of_the_new_mode() -> None:
    """After one sweep the linear mode misses ``f`` (Algorithm 2 simulates the linearized
    model); the nonlinear mode is a trajectory of ``dynamics.step``."""
    d, cost, x0 = random_lq_problem(2, T=6)
    dyn = Quadratic(d.A, d.B, d.c)
    linear = aico(dyn, cost, x0, max_iter=1, simulate="linear")
    nonlinear = aico(dyn, cost, x0, max_iter=1, simulate="nonlinear")
    # batched and single steps differ by round-off: 1e-12
    assert linear.info.dynamics_defect > 1e-3 and nonlinear.info.dynamics_defect < 1e-12


@pytest.mark.parametrize("compiled", [True, False])
def test_compiled_option_reaches_the_sweep(compiled: bool,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from ocskills.control.aico import riccati_kernel as rk
    from ocskills.control.aico import riccati_messages as rm

    called: list[str] = []
    for module, name in [(rk, "backward_kernel"), (rm, "_backward_reference")]:
        original = getattr(module, name)

        def spy(*args: Any, _f: Any = original, _n: str = name) -> Any:
            called.append(_n)
            return _f(*args)

        monkeypatch.setattr(module, name, spy)
    step, state = make_step(compiled=compiled)
    step(state, True, 0.0, 0)
    assert called == ["backward_kernel" if compiled else "_backward_reference"]
