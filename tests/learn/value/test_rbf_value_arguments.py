"""RBF value functions (the baseline of Sec. 3.5.3): features by hand, Q-learning, messages.

``phi(x)`` against the normalized Gaussians of the module docstring computed here
(``sigma_d = width * spacing_d``, the outer product over the axes, the nearest-centre
fallback when every Gaussian underflows), one Q-learning step
``w_a += alpha (r + gamma max_a' Q(x', a') - Q(x, a)) phi`` by hand, the agent's ties and
terminal steps, and every message in full. Tolerances: 1e-12 (round-off of the same sums);
seeds are named where a generator is used.
"""

from __future__ import annotations

import numpy as np
import pytest
from value_lq_task import LqTask

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.learn.graphs.environment import Traversal
from ocskills.learn.value.rbf_value import RbfAgent, RbfFeatures, RbfQLearning


def _normalized(x: float, centers: np.ndarray, sigma: float) -> np.ndarray:
    g = np.exp(-0.5 * ((x - centers) / sigma) ** 2)
    return np.asarray(g / g.sum())


def test_features_are_the_normalized_gaussians_of_the_grid() -> None:
    f = RbfFeatures(np.array([0.0, -1.0]), np.array([3.0, 1.0]), (4, 3), width=0.5)
    np.testing.assert_array_equal(f.centers[0], [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_array_equal(f.centers[1], [-1.0, 0.0, 1.0])
    assert f.sigma == pytest.approx([0.5, 0.5], abs=1e-15) and f.n_features == 12
    x = np.array([1.2, 0.3])
    expect = np.outer(_normalized(1.2, f.centers[0], 0.5), _normalized(0.3, f.centers[1], 0.5))
    np.testing.assert_allclose(f(x), expect.ravel(), rtol=0, atol=1e-12)
    assert RbfFeatures(np.zeros(1), np.full(1, 2.0), (5,)).sigma == pytest.approx([0.35])  # 0.7


def test_a_single_center_and_the_far_away_fallback() -> None:
    one = RbfFeatures(np.array([2.0]), np.array([4.0]), (1,), width=0.25)
    np.testing.assert_array_equal(one.centers[0], [2.0])
    assert one.sigma == pytest.approx([0.5], abs=1e-15)  # (4 - 2) / 1 * 0.25
    np.testing.assert_array_equal(one(np.array([3.0])), [1.0])
    f = RbfFeatures(np.zeros(1), np.ones(1), (3,), width=0.1)
    # every Gaussian underflows at x = 100 or -100: the nearest centre takes the weight 1
    np.testing.assert_array_equal(f(np.array([100.0])), [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(f(np.array([-100.0])), [1.0, 0.0, 0.0])


def test_feature_messages_in_full() -> None:
    RbfFeatures(np.zeros(1), np.ones(1), (1,), width=1e-9)  # the boundaries are valid
    with pytest.raises(ConfigError, match=r"^counts must have 2 entries >= 1, got \(3,\)$"):
        RbfFeatures(np.zeros(2), np.ones(2), (3,))
    with pytest.raises(ConfigError, match=r"^rbf box must be finite and non-empty, got "
                                          r"\[\[0\.\], \[0\.\]\]$"):
        RbfFeatures(np.zeros(1), np.zeros(1), (3,))
    with pytest.raises(ConfigError, match=r"^rbf box must be finite and non-empty, got "
                                          r"\[\[0\.\], \[inf\]\]$"):
        RbfFeatures(np.zeros(1), np.full(1, np.inf), (3,))
    with pytest.raises(ConfigError, match=r"^rbf box must be finite and non-empty, got "
                                          r"\[\[-inf\], \[1\.\]\]$"):
        RbfFeatures(np.full(1, -np.inf), np.ones(1), (3,))
    for width in (0.0, -1.0, float("nan")):
        with pytest.raises(ConfigError, match=rf"^width must be positive, got {width}$"):
            RbfFeatures(np.zeros(1), np.ones(1), (3,), width=width)


def test_q_learning_step_by_hand() -> None:
    ql = RbfQLearning(3, 2, alpha=0.25, gamma=0.5, initial_value=2.0)
    np.testing.assert_array_equal(ql.weights, np.full((2, 3), 2.0))
    ql.weights[1] = [0.0, 4.0, -4.0]
    phi, phi2 = np.array([0.5, 0.5, 0.0]), np.array([0.0, 0.25, 0.75])
    # Q(x', .) = [2, -2]: the max is action 0's 2 (the mean would be 0)
    delta = ql.update(phi, 1, -1.0, phi2)
    assert delta == pytest.approx(-1.0 + 0.5 * 2.0 - 2.0, abs=1e-12)
    np.testing.assert_allclose(ql.weights[1], [0.0, 4.0, -4.0] + 0.25 * delta * phi, atol=1e-12)
    np.testing.assert_array_equal(ql.weights[0], [2.0, 2.0, 2.0])  # other actions unchanged
    d2 = ql.update(phi2, 0, 3.0, None)  # terminal: the target is the reward
    assert d2 == pytest.approx(3.0 - 2.0, abs=1e-12)
    default = RbfQLearning(1, 1)
    assert (default.alpha, default.gamma) == (0.5, 0.99)
    np.testing.assert_array_equal(default.weights, [[0.0]])
    RbfQLearning(1, 1, alpha=1e-9, gamma=1.0)  # the boundaries are valid
    for args in ((0, 1, 0.5, 0.9), (1, 0, 0.5, 0.9), (1, 1, 0.0, 0.9), (1, 1, 0.5, 0.0),
                 (1, 1, 0.5, 1.5)):
        with pytest.raises(ConfigError, match=r"^need n_features, n_actions >= 1, alpha > 0, "
                                              r"gamma in \(0, 1\]$"):
            RbfQLearning(*args)


def test_agent_greedy_ties_and_terminal_steps() -> None:
    task = LqTask(horizon_steps=3)
    features = RbfFeatures(-np.ones(1), np.ones(1), (3,))
    agent = RbfAgent(task, features, np.array([[-1.0], [0.0], [1.0]]), rng=0, alpha=1.0,
                     gamma=0.5, initial_value=-1.0)
    assert agent.learner.weights.shape == (3, 3) and agent.epsilon == 0.1
    np.testing.assert_array_equal(agent.learner.weights, np.full((3, 3), -1.0))
    default = RbfAgent(task, features, np.zeros((2, 1)))
    assert default.action_steps == 1 and (default.learner.alpha, default.learner.gamma) == (
        0.5, 0.99)
    np.testing.assert_array_equal(default.learner.weights, np.zeros((2, 3)))
    assert (agent.learner.alpha, agent.learner.gamma) == (1.0, 0.5)
    agent.learner.weights[2] += 1e-9  # action 2 best everywhere by 1e-9 (above the 1e-12 ties)
    assert {agent.greedy_action(np.array([0.3])) for _ in range(10)} == {2}
    agent.learner.weights[2] -= 1e-9
    picks = [agent.greedy_action(np.array([0.3])) for _ in range(10)]
    gen = np.random.default_rng(0)  # the agent's generator, seeded 0 (10 ties drawn above)
    for _ in range(10):
        gen.choice([2])
    assert picks == [int(gen.choice([0, 1, 2])) for _ in range(10)] and len(set(picks)) == 3
    agent.learner.weights[:] = 1e6  # large ties: max - 1e-12 rounds to max
    assert {agent.greedy_action(np.array([0.3])) for _ in range(30)} == {0, 1, 2}
    agent.learner.weights[:] = -1.0
    x, x2 = np.array([0.2]), np.array([0.5])
    phi = features(x)
    agent.learn_from(x, 1, Traversal(x2, -0.5, 0.1, True))  # terminal: no bootstrap
    assert agent.learner.q(phi)[1] == pytest.approx(-1.0 + (-0.5 + 1.0) * phi @ phi, abs=1e-12)
    before, q_next = agent.learner.q(phi)[0], agent.learner.q(features(x2))
    assert q_next[1] > q_next[0] == q_next[2]  # the max is action 1's (raised by the step)
    agent.learn_from(x, 0, Traversal(x2, -0.5, 0.1, False))  # bootstraps max Q(x2, .)
    delta = -0.5 + 0.5 * float(q_next[1]) - before
    assert agent.learner.q(phi)[0] - before == pytest.approx(delta * phi @ phi, abs=1e-12)


def test_features_normalize_a_total_below_one_and_check_the_state() -> None:
    # centres 0, 1, 2 with sigma 0.1: at x = 1.5 the two nearest Gaussians are exp(-12.5) each
    # (their sum is far below 1 but positive), so the normalization splits the weight evenly;
    # the nearest-centre fallback is only for a total that underflows to 0
    f = RbfFeatures(np.zeros(1), np.full(1, 2.0), (3,), width=0.1)
    g = np.exp(-0.5 * ((1.5 - np.array([0.0, 1.0, 2.0])) / 0.1) ** 2)
    assert 0.0 < g.sum() < 1e-5
    np.testing.assert_allclose(f(np.array([1.5])), g / g.sum(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(f(np.array([1.5]))[1:], [0.5, 0.5], rtol=0, atol=1e-12)
    two = RbfFeatures(np.zeros(2), np.ones(2), (2, 2))
    for bad in (np.zeros(3), np.zeros(1)):
        with pytest.raises(ShapeError, match=rf"^state must have shape \(2,\), got shape "
                                             rf"\({bad.size},\)$"):
            two(bad)
    with pytest.raises(BoundsError, match=r"^rbf box: lower bound 1 > upper bound 0 at index 0; "
                                          r"each lower bound must not exceed its upper bound$"):
        RbfFeatures(np.ones(1), np.zeros(1), (3,))
