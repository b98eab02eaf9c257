"""SMDP transitions of template episodes: discounted rewards, durations, states, terminals."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.value import (
    History,
    WrappedAngles,
    bellman_targets,
    collect_template_transitions,
    discounted_reward,
    episode_smdp_transitions,
    smdp_gamma,
)
from ocskills.movement.templates import (
    FixedSequence,
    UniformDecider,
    run_episode,
    swingup_templates,
)
from ocskills.tasks import make_task

DECISIONS: list[tuple[int, list[float]]] = [
    (0, [2.0, 4.0, 0.3]), (3, [4.0, 1.0, 0.4]), (4, [3.0, 0.5]), (5, [10.0, 2.0]),
]


def test_reward_is_the_hand_computed_discounted_sum() -> None:
    # r_k = sum_j exp(-0.2 j 0.05) (-c_j), summed by hand in a loop; round-off tolerance 1e-12
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    ep = run_episode(task, s, FixedSequence(DECISIONS), rng=0)
    data = episode_smdp_transitions(ep, s, beta=0.2, dt=task.dt, observe=WrappedAngles(1))
    for k, seg in enumerate(ep.segments):
        by_hand = 0.0
        for j in range(seg.n_steps):
            c = task.step_cost(seg.states[j], seg.controls[j], j)
            by_hand += np.exp(-0.2 * j * 0.05) * -c
        assert data.rewards[k] == pytest.approx(by_hand, rel=1e-12, abs=1e-12)
    np.testing.assert_array_equal(data.durations, [6, 8, 10, 400])
    np.testing.assert_array_equal(data.options, [0, 3, 4, 5])
    np.testing.assert_array_equal(data.terminals, [False, False, False, True])


def test_states_are_extended_by_the_last_torque_and_parameters_padded() -> None:
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    ep = run_episode(task, s, FixedSequence(DECISIONS), rng=0)
    data = episode_smdp_transitions(ep, s, 0.2, task.dt, WrappedAngles(1))
    assert data.n_s == 3 and data.n_a == 3
    np.testing.assert_array_equal(data.states[0, :2], WrappedAngles(1)(np.array([np.pi, 0.0])))
    assert data.states[0, 2] == 0.0  # no torque before the first template
    np.testing.assert_array_equal(data.states[2, 2], ep.segments[1].controls[-1, 0])
    np.testing.assert_array_equal(data.next_states[:-1], data.states[1:])
    np.testing.assert_array_equal(data.actions[2], [3.0, 0.5, 0.0])
    assert abs(data.states[1, 0]) <= np.pi  # wrapped observation


def test_smdp_targets_discount_by_the_template_duration() -> None:
    # eq. (7.4): r + exp(-beta d dt) V(s') with the base's gamma^d (tolerance 1e-12)
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    ep = run_episode(task, s, FixedSequence(DECISIONS), rng=0)
    data = episode_smdp_transitions(ep, s, 0.2, task.dt)
    v = np.array([1.0, 2.0, 3.0, 4.0])
    targets = bellman_targets(data, v, smdp_gamma(0.2, task.dt))
    expected = data.rewards + np.exp(-0.2 * data.durations * 0.05) * v * [1, 1, 1, 0]
    np.testing.assert_allclose(targets, expected, rtol=1e-12, atol=1e-12)


def test_collected_data_fill_one_history_split_by_template() -> None:
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    data, returns = collect_template_transitions(
        task, s, UniformDecider(s), n_episodes=2, rng=1, max_steps=200)
    assert len(returns) == 2
    h = History(3, 3)
    h.add(data)
    assert sum(h.data.of_option(p).n for p in range(6)) == len(h)
    assert h.data.of_option(0).n == 2  # every episode starts with m0


def test_bad_arguments() -> None:
    with pytest.raises(ConfigError, match="beta >= 0"):
        smdp_gamma(-0.1, 0.05)
    with pytest.raises(ConfigError, match="dt > 0"):
        smdp_gamma(0.2, np.nan)
    with pytest.raises(ConfigError, match="n_episodes"):
        s = swingup_templates()
        collect_template_transitions(make_task("pendulum-swingup"), s, UniformDecider(s), 0)
    assert discounted_reward(np.array([1.0, 2.0]), 0.5) == -2.0
