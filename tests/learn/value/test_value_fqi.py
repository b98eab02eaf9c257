"""FQI: SMDP discounting, convergence to the exact Q* of a finite MDP, per-option Q-functions."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Policy
from ocskills.learn.regression import TablePredictor, TabularRegressor
from ocskills.learn.value import (
    FiniteMax,
    FittedQIteration,
    GreedyFqi,
    Transitions,
    bellman_targets,
)


def test_bellman_targets_discount_gamma_to_the_duration() -> None:
    data = Transitions(
        np.zeros((3, 1)), np.zeros((3, 1)), np.array([1.0, 2.0, 3.0]), np.zeros((3, 1)),
        np.array([1, 3, 2]), np.array([False, False, True]), np.zeros(3, np.int64),
    )
    got = bellman_targets(data, np.array([10.0, 10.0, 10.0]), 0.5)
    # r + gamma^d V(s'), no value after a terminal state
    np.testing.assert_allclose(got, [1.0 + 5.0, 2.0 + 1.25, 3.0], rtol=0, atol=1e-15)


def test_smdp_fqi_discounts_each_transition_by_its_duration() -> None:
    """Two states: 0 -(a, r=1, d=3)-> 1 -(a, r=0, d=1)-> 1; from 1 a loop with reward 1, d=2.

    Exact: V(1) = 1 / (1 - gamma^2), Q(0) = 1 + gamma^3 V(1).
    """
    g = 0.9
    data = Transitions(
        np.array([[0.0], [1.0]]), np.zeros((2, 1)), np.array([1.0, 1.0]),
        np.array([[1.0], [1.0]]), np.array([3, 2]), np.zeros(2, bool), np.zeros(2, np.int64),
    )
    fqi = GreedyFqi(1, [0.0], [0.0], TabularRegressor(), FiniteMax(np.zeros((1, 1))),
                    gamma=g, iterations=600, seed=0)
    fqi.add(data)
    fqi.fit()
    v1 = 1.0 / (1.0 - g**2)
    q = fqi.q.predict(np.array([[0.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(q, [1.0 + g**3 * v1, v1], rtol=1e-12)  # gamma^600 ~ 1e-28


def finite_mdp(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """5 states, 3 actions; transition probabilities in quarters, rewards in [-1, 1]."""
    rng = np.random.default_rng(seed)
    counts = np.zeros((5, 3, 5))
    for s in range(5):
        for a in range(3):
            np.add.at(counts[s, a], rng.integers(0, 5, 4), 1.0)
    return counts / 4.0, rng.uniform(-1, 1, (5, 3))


@pytest.mark.parametrize("seed", [0, 1])
def test_fqi_with_exact_regressor_converges_to_value_iteration(seed: int) -> None:
    P, R = finite_mdp(seed)
    g = 0.9
    q_star = np.zeros((5, 3))
    for _ in range(2000):  # exact value iteration
        q_star = R + g * P @ q_star.max(axis=1)
    # the history holds every (s, a) four times, its next states in the exact proportions
    s_list, a_list, s2_list = [], [], []
    for s in range(5):
        for a in range(3):
            nxt = np.repeat(np.arange(5), (P[s, a] * 4).round().astype(int))
            s_list += [s] * 4
            a_list += [a] * 4
            s2_list += list(nxt)
    states = np.array(s_list, float)[:, None]
    actions = np.array(a_list, float)[:, None]
    rewards = R[np.array(s_list), np.array(a_list)]
    candidates = np.arange(3, dtype=np.float64)[:, None]  # the actions 0, 1, 2
    fqi = GreedyFqi(1, [0.0], [2.0], TabularRegressor(), FiniteMax(candidates),
                    gamma=g, iterations=400, seed=0)
    fqi.add(Transitions.flat(states, actions, rewards, np.array(s2_list, float)[:, None]))
    fqi.fit()
    grid = np.array([[s, a] for s in range(5) for a in range(3)], float)
    # residual gamma^400 |Q*| ~ 1e-18 plus round-off of 400 averaged backups
    np.testing.assert_allclose(fqi.q.predict(grid).reshape(5, 3), q_star, rtol=0, atol=1e-10)
    greedy = fqi.greedy_actions(np.arange(5, dtype=np.float64)[:, None])[:, 0]
    np.testing.assert_array_equal(greedy, q_star.argmax(axis=1))


def test_fit_errors() -> None:
    fqi = GreedyFqi(1, [0.0], [1.0], TabularRegressor(), FiniteMax(np.zeros((1, 1))))
    with pytest.raises(ConfigError, match="empty"):
        fqi.fit()
    with pytest.raises(ConfigError, match="gamma"):
        GreedyFqi(1, [0.0], [1.0], TabularRegressor(), FiniteMax(np.zeros((1, 1))), gamma=1.5)
    with pytest.raises(ConfigError, match="2-D"):
        GreedyFqi(1, [0.0], [1.0], TabularRegressor(), FiniteMax(np.zeros((1, 2))))


class PerOptionFqi(FittedQIteration):
    """A learner with one tabular Q^p per option and V = max_p Q^p (the design of ch. 7)."""

    def __init__(self, n_options: int, gamma: float) -> None:
        super().__init__(1, [0.0], [0.0], gamma, iterations=300, seed=0)
        self.n_options = n_options
        self.q_options: dict[int, TablePredictor] = {}

    def iterate(self, data: Transitions, targets: np.ndarray) -> np.ndarray:
        for p in range(self.n_options):
            mine = data.of_option(p)
            self.q_options[p] = TabularRegressor(default=-1e9).fit(
                mine.state_actions, targets[data.options == p]
            )
        return self.values(data.next_states)

    def values(self, states: np.ndarray) -> np.ndarray:
        z = np.hstack([states, np.zeros_like(states)])
        return np.max([q.predict(z) for q in self.q_options.values()], axis=0)

    def improve(self, data: Transitions) -> None:
        pass

    def policy(self, observe: object, explore: bool) -> Policy:
        raise NotImplementedError


def test_per_option_value_functions_on_a_semi_mdp() -> None:
    """States 0, 1 -> terminal 2. Option 0: one step to s + 1, r = -1. Option 1 at state 0:
    r = -0.5 over d = 3 steps to state 1. Exact: V(1) = -1, Q^0(0) = -1 + g V(1),
    Q^1(0) = -0.5 + g^3 V(1)."""
    g = 0.9
    data = Transitions(
        np.array([[0.0], [1.0], [0.0]]), np.zeros((3, 1)), np.array([-1.0, -1.0, -0.5]),
        np.array([[1.0], [2.0], [1.0]]), np.array([1, 1, 3]), np.array([False, True, False]),
        np.array([0, 0, 1]),
    )
    learner = PerOptionFqi(2, g)
    learner.add(data)
    learner.fit()
    q0 = learner.q_options[0].predict(np.array([[0.0, 0.0], [1.0, 0.0]]))
    q1 = learner.q_options[1].predict(np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(q0, [-1.0 - g, -1.0], rtol=1e-14)
    np.testing.assert_allclose(q1, [-0.5 - g**3], rtol=1e-14)
    np.testing.assert_allclose(learner.values(np.array([[0.0]])), [-0.5 - g**3], rtol=1e-14)
