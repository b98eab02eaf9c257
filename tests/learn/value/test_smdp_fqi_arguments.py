"""SMDP FQI's defaults, the decisions before any data and the soft-max draw of the decider."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.value import SmdpFqi, TabularValue, Transitions, softmax_selection
from ocskills.movement.templates import PDBalancer, SigmoidTemplate, TemplateSet


def template_set() -> TemplateSet:
    """Template A (3 parameters, bounds below) and the episode-ending B (2 parameters)."""
    a = SigmoidTemplate("A", "ascending", 1.0, np.array([0.0, 0.1, 0.05]),
                        np.array([5.0, 10.0, 2.0]))
    b = PDBalancer("B", np.zeros(2), np.ones(2))
    return TemplateSet((a, b), 0, {0: (0, 1), 1: ()})


def fitted(explore_seed: int = 0) -> SmdpFqi:
    """A has value -1 at z = [1, 0] and B -2.5 (terminal one-step transitions, exact table)."""
    z = np.array([[1.0, 0.0], [1.0, 0.0]])
    data = Transitions(z, np.array([[1.0, 1.0, 0.05], [0.0, 0.0, 0.0]]),
                       np.array([-1.0, -2.5]), z, np.array([1, 1]), np.array([True, True]),
                       np.array([0, 1]))
    fqi = SmdpFqi(template_set(), [TabularValue(), TabularValue()], n_s=1, beta=0.2, dt=1.0,
                  iterations=2, temperature=0.5, seed=explore_seed)
    fqi.add(data)
    fqi.fit()
    return fqi


class RecordingRng:
    """Stands in for a Generator: records ``choice``'s probabilities and picks index 1."""

    def __init__(self) -> None:
        self.p: list[np.ndarray] = []

    def choice(self, n: int, p: np.ndarray) -> int:
        assert n == len(p)
        self.p.append(np.asarray(p))
        return 1


def test_defaults_are_the_explicit_settings() -> None:
    """beta = 0.2 1/s (Sec. 7.5.1.1), dt = 0.05 s, L = 50, T = 1; the seed reaches the rng;
    the parameters are unbounded."""
    ts = template_set()
    default = SmdpFqi(ts, [TabularValue(), TabularValue()], n_s=1, seed=4)
    explicit = SmdpFqi(ts, [TabularValue(), TabularValue()], n_s=1, beta=0.2, dt=0.05,
                       iterations=50, temperature=1.0, seed=4)
    assert default.gamma == explicit.gamma == pytest.approx(np.exp(-0.01), rel=1e-15)
    assert (default.iterations, default.temperature) == (50, 1.0)
    assert default.rng.random() == explicit.rng.random() == np.random.default_rng(4).random()
    assert np.all(default.lower == -np.inf) and np.all(default.upper == np.inf)
    assert default.lower.shape == (ts.k_max,)


def test_before_any_data_every_value_is_minus_infinity_and_w_is_uniform() -> None:
    """No template has data: V^p = -inf, selection uniform, parameters uniform in the box."""
    fqi = SmdpFqi(template_set(), [TabularValue(), TabularValue()], n_s=1, seed=0)
    v = fqi.template_values(np.zeros((3, 2)))
    assert v.shape == (2, 3) and np.all(v == -np.inf)
    np.testing.assert_array_equal(fqi.values_after(np.zeros((2, 2)), [0, 1]), [0.0, 0.0])
    m = fqi.templates.templates[0]
    rng = np.random.default_rng(5)
    draws = []
    for _ in range(200):
        dec = fqi.decider(explore=False).decide(np.zeros(1), np.zeros(1), (0,), 0, rng)
        assert dec is not None and dec[0] == 0
        draws.append(dec[1])
    w = np.array(draws)
    assert np.all(w >= m.lower) and np.all(w <= m.upper)
    # 200 uniform draws (seed 5) reach into the top and bottom tenth of each range
    span = m.upper - m.lower
    assert np.all(w.max(axis=0) > m.upper - 0.1 * span)
    assert np.all(w.min(axis=0) < m.lower + 0.1 * span)


def test_the_exploring_decider_draws_from_the_softmax_over_the_allowed_templates() -> None:
    """``decider()`` explores by default: p = softmax(V^p(z) / T) over ``allowed`` goes to the
    generator (T = 0.5; values -1 and -2.5 of the table, round-off 1e-12)."""
    fqi = fitted()
    rng = RecordingRng()
    dec = fqi.decider().decide(np.ones(1), np.zeros(1), (0, 1), 0, rng)  # type: ignore[arg-type]
    assert dec is not None
    p, w = dec
    expected = softmax_selection(np.array([-1.0, -2.5]), 0.5)
    np.testing.assert_allclose(rng.p[0], expected, rtol=0, atol=1e-12)
    assert p == 1  # the recording generator picked index 1 of allowed: B
    np.testing.assert_array_equal(w, [0.0, 0.0])
    # the greedy decider takes the maximum and does not draw
    greedy_rng = RecordingRng()
    dec = fqi.decider(explore=False).decide(np.ones(1), np.zeros(1), (0, 1), 0,
                                            greedy_rng)  # type: ignore[arg-type]
    assert dec is not None
    p, w = dec
    assert p == 0 and greedy_rng.p == []
    np.testing.assert_array_equal(w, [1.0, 1.0, 0.05])


def test_policy_message_in_full() -> None:
    with pytest.raises(ConfigError,
                       match=r"^SmdpFqi decides templates: use decider\(\) with run_episode$"):
        fitted().policy(lambda x: x, False)
