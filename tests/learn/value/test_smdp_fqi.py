"""SMDP FQI (eq. (7.4)) with an exact regressor on a tiny semi-MDP whose values are known."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.value import (
    SmdpFqi,
    TabularValue,
    Transitions,
    WrappedAngles,
    softmax_selection,
)
from ocskills.movement.templates import PDBalancer, SigmoidTemplate, TemplateSet

BETA = 0.2
W1, W2 = [1.0, 1.0, 0.05], [2.0, 1.0, 0.05]


def template_set(a_successors: tuple[int, ...]) -> TemplateSet:
    """Template A (index 0, 3 parameters) and the episode-ending B (index 1, 2 parameters)."""
    a = SigmoidTemplate("A", "ascending", 1.0, np.array([0.0, 0.1, 0.05]),
                        np.array([5.0, 10.0, 2.0]))
    b = PDBalancer("B", np.zeros(2), np.ones(2))
    return TemplateSet((a, b), 0, {0: a_successors, 1: ()})


def data() -> Transitions:
    """States s in {0, 1} (z = [s, u_t = 0]), goal 2; dt = 1 s, so gamma^d = exp(-0.2 d)."""
    s = np.array([[0.0], [0.0], [1.0], [0.0], [1.0]])
    s2 = np.array([[1.0], [1.0], [2.0], [2.0], [2.0]])
    z, z2 = np.hstack([s, np.zeros((5, 1))]), np.hstack([s2, np.zeros((5, 1))])
    actions = np.array([W1, W2, W1, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    return Transitions(
        z, actions, np.array([-1.0, -1.5, -1.0, -2.0, -2.5]), z2,
        np.array([3, 3, 1, 4, 4]), np.array([False, False, True, True, True]),
        np.array([0, 0, 0, 1, 1]),
    )


def learner(a_successors: tuple[int, ...]) -> SmdpFqi:
    fqi = SmdpFqi(template_set(a_successors), [TabularValue(), TabularValue()], n_s=1,
                  beta=BETA, dt=1.0, iterations=10, seed=0)
    fqi.add(data())
    fqi.fit()
    return fqi


def test_values_with_a_followed_by_a_or_b() -> None:
    # V(1) = max(V^A(1) = -1, V^B(1) = -2.5) = -1; Q^A(0, w1) = -1 + exp(-0.6) (-1),
    # Q^A(0, w2) = -1.5 + exp(-0.6) (-1), V^B(0) = -2; exact regressor: round-off 1e-12
    fqi = learner((0, 1))
    v = fqi.template_values(np.array([[0.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(v[0], [-1.0 - np.exp(-0.6), -1.0], atol=1e-12)
    np.testing.assert_allclose(v[1], [-2.0, -2.5], atol=1e-12)
    dec = fqi.decider(explore=False).decide(np.zeros(1), np.zeros(1), (0, 1), 0,
                                            np.random.default_rng(0))
    assert dec is not None
    assert dec[0] == 0
    np.testing.assert_array_equal(dec[1], W1)


def test_successor_relation_restricts_the_maximum() -> None:
    # A -> B only: V after A at s' = 1 is V^B(1) = -2.5, so Q^A(0, w1) = -1 + exp(-0.6) (-2.5)
    # < V^B(0) = -2 and B is chosen at s = 0 (round-off 1e-12)
    fqi = learner((1,))
    v = fqi.template_values(np.array([[0.0, 0.0]]))
    assert v[0, 0] == pytest.approx(-1.0 - 2.5 * np.exp(-0.6), abs=1e-12)
    np.testing.assert_allclose(fqi.values_after(np.array([[1.0, 0.0]] * 2), [0, 1]),
                               [-2.5, 0.0], atol=1e-12)  # nothing follows B: value 0
    dec = fqi.decider(explore=False).decide(np.zeros(1), np.zeros(1), (0, 1), 0,
                                            np.random.default_rng(0))
    assert dec is not None and dec[0] == 1


def test_softmax_selection() -> None:
    # exp(V / T) normalized over finite values (tolerance 1e-12)
    p = softmax_selection(np.array([0.0, -np.inf, 1.0]), 0.5)
    np.testing.assert_allclose(p, [1 / (1 + np.e**2), 0.0, np.e**2 / (1 + np.e**2)], atol=1e-12)
    np.testing.assert_allclose(softmax_selection(np.full(2, -np.inf), 1.0), [0.5, 0.5])


def test_exploring_decider_samples_the_softmax() -> None:
    # frequencies of 4000 draws (seed 1) within 0.03 of the soft-max probabilities at s = 0
    fqi = learner((0, 1))
    dec = fqi.decider(WrappedAngles(1), explore=True)
    rng = np.random.default_rng(1)
    picks = [dec.decide(np.zeros(1), np.zeros(1), (0, 1), 0, rng) for _ in range(4000)]
    share_a = np.mean([d is not None and d[0] == 0 for d in picks])
    p = softmax_selection(np.array([-1.0 - np.exp(-0.6), -2.0]), 1.0)
    assert share_a == pytest.approx(p[0], abs=0.03)


def test_bad_input() -> None:
    with pytest.raises(ConfigError, match="one model per template"):
        SmdpFqi(template_set((0, 1)), [TabularValue()], n_s=1)
    with pytest.raises(ConfigError, match="temperature"):
        SmdpFqi(template_set((0, 1)), [TabularValue(), TabularValue()], n_s=1, temperature=0.0)
    with pytest.raises(ConfigError, match="decider"):
        learner((0, 1)).policy(WrappedAngles(1), True)
    with pytest.raises(ConfigError, match="fit it first"):
        TabularValue().greedy(np.zeros((1, 1)))
    with pytest.raises(ConfigError, match="durations"):
        Transitions(np.zeros((1, 2)), np.zeros((1, 3)), np.zeros(1), np.zeros((1, 2)),
                    np.array([0]), np.array([False]), np.array([0]))
