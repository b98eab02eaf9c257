"""Batch data: transitions, the growing history, collection from a task, errors."""

from __future__ import annotations

import numpy as np
import pytest
from value_lq_task import LqTask

from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError
from ocskills.learn.value import (
    History,
    Transitions,
    WrappedAngles,
    collect_transitions,
    concatenate,
)


class ConstantPolicy:
    def __init__(self, u: float) -> None:
        self.u = u

    def act(self, x: np.ndarray, t: int) -> np.ndarray:
        return np.array([self.u])


def block(n: int, n_a: int = 1, seed: int = 0) -> Transitions:
    rng = np.random.default_rng(seed)
    return Transitions.flat(
        rng.standard_normal((n, 2)), rng.standard_normal((n, n_a)), rng.standard_normal(n),
        rng.standard_normal((n, 2)),
    )


def test_history_grows_and_keeps_order() -> None:
    h = History(2, 1)
    a, b = block(3, seed=0), block(4, seed=1)
    h.add(a)
    h.add(b)
    assert len(h) == 7
    np.testing.assert_array_equal(h.data.states, np.vstack([a.states, b.states]))  # exact copy
    h.keep(np.arange(7) >= 3)
    np.testing.assert_array_equal(h.data.rewards, b.rewards)


def test_bad_input_gives_clear_errors() -> None:
    h = History(2, 1)
    with pytest.raises(ConfigError, match="empty"):
        h.require()
    with pytest.raises(ShapeError, match="actions"):
        h.add(block(3, n_a=2))  # wrong action dimension
    states = np.zeros((2, 2))
    with pytest.raises(NonFiniteError, match="rewards"):
        Transitions.flat(states, np.zeros((2, 1)), np.array([0.0, np.nan]), states)
    with pytest.raises(ConfigError, match="durations"):
        Transitions(states, np.zeros((2, 1)), np.zeros(2), states, np.array([1, 0]),
                    np.zeros(2, bool), np.zeros(2, np.int64))
    with pytest.raises(ShapeError, match="next_states"):
        Transitions.flat(states, np.zeros((2, 1)), np.zeros(2), np.zeros((3, 2)))
    with pytest.raises(ConfigError, match=r"concatenate needs at least one block of transitions"):
        concatenate()


def test_collection_from_fixed_and_random_starts() -> None:
    task = LqTask(horizon_steps=5)
    data = collect_transitions(task, ConstantPolicy(0.5), n_fixed=2, n_random=3, rng=0)
    assert data.n == 25 and data.n_s == 1 and data.n_a == 1
    assert np.all(data.durations == 1) and not data.terminals.any()
    starts = data.states[::5, 0]
    np.testing.assert_array_equal(starts[:2], [1.0, 1.0])  # fixed start
    assert np.all(np.abs(starts[2:]) < 1.0) and len(set(starts[2:])) == 3  # random starts
    # s' follows the task's step and r = -c(s, a): x' = x + 0.1 u, c = 0.1 (x^2 + 0.1 u^2)
    np.testing.assert_allclose(data.next_states, data.states + 0.05, rtol=0, atol=1e-15)
    expect = -0.1 * (data.states[:, 0] ** 2 + 0.1 * 0.25)
    np.testing.assert_allclose(data.rewards, expect, rtol=1e-14)
    with pytest.raises(ConfigError,
                       match=r"need n_fixed >= 0, n_random >= 0 and at least one episode, got 0,"):
        collect_transitions(task, ConstantPolicy(0.0), n_fixed=0, n_random=0)


def test_terminal_flag_on_the_last_transition() -> None:
    class Ends(LqTask):
        def terminated(self, x: np.ndarray) -> bool:
            return bool(x[0] > 1.15)

    data = collect_transitions(Ends(horizon_steps=10), ConstantPolicy(1.0), 1, 0, rng=0)
    assert data.n == 2  # 1 -> 1.1 -> 1.2 (terminal)
    np.testing.assert_array_equal(data.terminals, [False, True])


def test_wrapped_angles() -> None:
    obs = WrappedAngles(1)(np.array([[3 * np.pi / 2, 5.0], [-np.pi / 2, 1.0]]))
    np.testing.assert_allclose(obs, [[-np.pi / 2, 5.0], [-np.pi / 2, 1.0]], atol=1e-15)
