"""RBF value-function approximation (the baseline of thesis Fig. 3.8)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError
from ocskills.learn.value.prioritized_sweeping import grid_actions
from ocskills.learn.value.rbf_value import RbfAgent, RbfFeatures, RbfQLearning
from ocskills.tasks import make_task


def test_features_are_normalized_and_peak_at_the_center() -> None:
    f = RbfFeatures(np.zeros(2), np.ones(2), (5, 3))
    assert f.n_features == 15
    rng = np.random.default_rng(0)
    for x in rng.uniform(-0.2, 1.2, (10, 2)):
        phi = f(x)
        assert phi.sum() == pytest.approx(1.0, abs=1e-12) and np.all(phi >= 0)
    # the feature of the center (0.5, 1.0) is the largest at that point
    assert int(np.argmax(f(np.array([0.5, 1.0])))) == 2 * 3 + 2
    with pytest.raises(ConfigError, match=r"counts must have 2 entries >= 1, got \(0, 3\)"):
        RbfFeatures(np.zeros(2), np.ones(2), (0, 3))
    with pytest.raises(NonFiniteError,
                       match=r"state must be finite \(no NaN or inf\), found non-finite entries"):
        f(np.array([np.nan, 0.0]))


def test_q_learning_step_moves_q_by_alpha_delta_phi_squared() -> None:
    f = RbfFeatures(np.zeros(1), np.ones(1), (4,))
    ql = RbfQLearning(f.n_features, 2, alpha=0.3, gamma=0.9)
    phi, phi2 = f(np.array([0.2])), f(np.array([0.6]))
    ql.weights[0] = np.array([1.0, -1.0, 0.5, 0.0])
    q_before, q_next = ql.q(phi)[1], ql.q(phi2).max()
    delta = ql.update(phi, 1, -1.0, phi2)
    assert delta == pytest.approx(-1.0 + 0.9 * q_next - q_before, abs=1e-12)
    # exact algebra of one step (round-off): Q changes by alpha delta |phi|^2
    assert ql.q(phi)[1] - q_before == pytest.approx(0.3 * delta * float(phi @ phi), abs=1e-12)
    # terminal: no bootstrap
    ql2 = RbfQLearning(f.n_features, 1, alpha=1.0 / float(phi @ phi))
    ql2.update(phi, 0, -2.0, None)
    assert ql2.q(phi)[0] == pytest.approx(-2.0, abs=1e-12)


def test_agent_runs_bounded_on_the_dynamic_puddle_world() -> None:
    task = make_task("puddle-dynamic-2d")
    lo, hi = task.state_bounds
    agent = RbfAgent(task, RbfFeatures(lo, hi, (5, 5, 3, 3)),
                     grid_actions(*task.control_bounds), action_steps=1, rng=0)
    agent.train(30.0)
    assert 30.0 <= agent.training_time <= 30.0 + task.horizon * task.dt
    ret, _ = agent.evaluate()
    assert np.isfinite(ret) and np.all(np.isfinite(agent.learner.weights))
