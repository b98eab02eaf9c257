"""The one roll-out loop: single and batched roll-outs, noise, clipping, termination, errors."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.plan import TimeVaryingLinearPolicy
from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.rollout import Simulation, simulate, simulator_step

A = np.array([[1.0, 0.1], [-0.2, 0.95]])
B = np.array([[0.0], [0.1]])
X0 = np.array([1.0, -0.5])


def _linear(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
    return x @ A.T + u @ B.T + 0.01 * t


class _Dyn:
    """The same linear system as a Dynamics (time-invariant part only)."""

    n_x, n_u, dt = 2, 1, 0.1

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return x @ A.T + u @ B.T

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return A, B


def _law(T: int, seed: int = 0, bound: float = np.inf) -> TimeVaryingLinearPolicy:
    rng = np.random.default_rng(seed)
    return TimeVaryingLinearPolicy(rng.normal(size=(T, 1, 2)), rng.normal(size=(T, 1)),
                                   np.array([-bound]), np.array([bound]))


def test_single_rollout_is_the_recursion() -> None:
    # a_t = pi(x_t, t), u_t = clip(a_t + eps_t), x_{t+1} = f(x_t, u_t, t), evaluated by hand in
    # the same order: equal to round-off exactly (seed 1)
    T = 12
    law = _law(T, bound=0.8)
    eps = np.random.default_rng(1).normal(size=(T, 1))
    run = simulate(_linear, law, X0, eps, (-0.5, 0.5))
    assert isinstance(run, Simulation) and run.n_steps == T and not run.terminated
    x = X0
    for t in range(T):
        a = law.act(x, t)
        u = np.clip(a + eps[t], -0.5, 0.5)
        np.testing.assert_array_equal(run.actions[t], a)
        np.testing.assert_array_equal(run.controls[t], u)
        x = _linear(x, u, t)
        np.testing.assert_array_equal(run.states[t + 1], x)
    assert np.max(np.abs(run.controls)) == 0.5  # the clip is active
    np.testing.assert_array_equal(run.step_costs, np.zeros(T))  # no hook


def test_termination_and_stage_costs() -> None:
    # the roll-out stops at the first terminal state; the hook sees (x_t, u_t, x_{t+1}, t)
    seen: list[int] = []

    def cost(x: np.ndarray, u: np.ndarray, x_next: np.ndarray, t: int) -> float:
        seen.append(t)
        return float(x_next[0] - x[0]) + 100.0 * t

    controls = np.ones((30, 1))
    run = simulate(_Dyn(), controls, np.zeros(2), terminated=lambda x: bool(x[1] > 0.35),
                   stage_cost=cost)
    first = int(np.argmax(run.states[:, 1] > 0.35))
    assert run.terminated and run.n_steps == first and 0 < first < 30
    assert seen == list(range(first))
    np.testing.assert_allclose(run.step_costs, np.diff(run.states[:, 0]) + 100.0 * np.arange(first),
                               rtol=0, atol=1e-15)
    # a terminal initial state: no step
    none = simulate(_Dyn(), controls, np.zeros(2), terminated=lambda x: True)
    assert none.terminated and none.n_steps == 0 and none.states.shape == (1, 2)


def test_batched_affine_law_equals_single_rollouts() -> None:
    # B = 5 noisy roll-outs of one law side by side equal the single roll-outs row by row
    # (matrix products in another order: 1e-12 relative; seed 2); the law's bounds and the
    # loop's bounds are both applied, and steps past the horizon reuse the last gains
    T, n = 8, 5
    law = _law(T - 2, seed=3, bound=1.0)
    eps = np.random.default_rng(2).normal(size=(n, T, 1))
    batch = simulate(_linear, law, X0, eps, (-0.9, 0.9), n_steps=T)
    assert batch.states.shape == (n, T + 1, 2) and batch.controls.shape == (n, T, 1)
    for b in range(n):
        one = simulate(_linear, law, X0, eps[b], (-0.9, 0.9))
        np.testing.assert_allclose(batch.states[b], one.states, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batch.actions[b], one.actions, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(batch.actions)) <= 1.0 and np.max(np.abs(batch.controls)) <= 0.9
    # open-loop sequences from several initial states
    x0s = np.array([[0.0, 0.0], [1.0, 2.0]])
    U = np.random.default_rng(4).normal(size=(2, 6, 1))
    ol = simulate(_Dyn(), U, x0s)
    for b in range(2):
        np.testing.assert_allclose(ol.states[b], simulate(_Dyn(), U[b], x0s[b]).states,
                                   rtol=1e-12, atol=1e-14)


def test_divergence_names_label_and_step() -> None:
    def blowup(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
        if t == 3:
            raise DivergenceError("model exploded")
        return x

    with pytest.raises(DivergenceError, match="my run diverged at step 3: model exploded"):
        simulate(blowup, np.zeros((5, 1)), X0, label="my run")

    def nan_at_2(x: np.ndarray, u: np.ndarray, t: int) -> np.ndarray:
        return np.full_like(x, np.nan) if t == 2 else x

    with pytest.raises(DivergenceError, match="non-finite state at step 2"):
        simulate(nan_at_2, np.zeros((5, 1)), X0)
    with pytest.raises(DivergenceError, match="non-finite state at step 2"):
        simulate(nan_at_2, np.zeros((3, 5, 1)), X0)
    unchecked = simulate(nan_at_2, np.zeros((5, 1)), X0, check_finite=False)
    assert np.all(np.isnan(unchecked.states[3:]))


def test_simulator_step_drives_a_stateful_simulator() -> None:
    class Counter:
        def reset(self, x: np.ndarray) -> None:
            self.x = np.array(x, dtype=float)

        def step(self, u: np.ndarray) -> np.ndarray:
            self.x = self.x + u[0]
            return self.x.copy()

    run = simulate(simulator_step(Counter(), X0), np.ones((4, 1)), X0)
    np.testing.assert_array_equal(run.states[-1], X0 + 4.0)


def test_bad_arguments() -> None:
    class Wrong:
        def act(self, x: np.ndarray, t: int) -> np.ndarray:
            return np.zeros(2)

    with pytest.raises(ShapeError, match="policy output at step 0"):
        simulate(_Dyn(), Wrong(), X0, n_steps=3)
    with pytest.raises(ConfigError, match="n_steps"):
        simulate(_Dyn(), Wrong(), X0)  # nothing fixes the horizon
    with pytest.raises(ConfigError, match="n_steps"):
        simulate(_Dyn(), np.zeros((3, 1)), X0, n_steps=-1)
    with pytest.raises(ShapeError, match=r"controls must have shape \(4, 1\), got shape \(3, 1\)"):
        simulate(_Dyn(), np.zeros((3, 1)), X0, n_steps=4)  # fewer controls than steps
    with pytest.raises(ConfigError, match="step must be"):
        simulate("model", np.zeros((3, 1)), X0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="affine law or open-loop"):
        simulate(_Dyn(), Wrong(), np.zeros((2, 2)), n_steps=3)
    with pytest.raises(ConfigError, match="termination"):
        simulate(_Dyn(), np.zeros((2, 3, 1)), X0, terminated=lambda x: False)
    with pytest.raises(ShapeError,
                       match=r"batch \(x0, noise, controls\) must have shape \(3,\), got shape"):
        simulate(_Dyn(), np.zeros((2, 3, 1)), np.zeros((3, 2)))  # batch sizes 2 and 3
    with pytest.raises(ShapeError, match="policy gains K"):
        simulate(_Dyn(), _law(3), np.zeros((2, 3)))  # gains for n_x = 2, states with n_x = 3
    with pytest.raises(ConfigError, match="control dimension"):
        simulate(_linear, Wrong(), X0, n_steps=3)
