"""Executing motion templates on the pendulum swing-up: torques, durations, successors, caps."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError
from ocskills.movement.templates import (
    FixedSequence,
    UniformDecider,
    run_episode,
    run_template,
    swingup_templates,
)
from ocskills.tasks import make_task

DECISIONS: list[tuple[int, list[float]]] = [
    (0, [2.0, 4.0, 0.3]), (3, [4.0, 1.0, 0.4]), (4, [3.0, 0.5]), (5, [10.0, 2.0]),
]


def test_template_torques_follow_the_profile_and_duration() -> None:
    # applied torque j = clip(u_p(x_j, j dt; w)), 0.4 s / 0.05 s = 8 steps; round-off 1e-12
    task = make_task("pendulum-swingup")
    m3 = swingup_templates().templates[3]
    w = np.array([4.0, 1.0, 0.4])
    seg = run_template(task, m3, w, np.array([np.pi, 0.0]), np.zeros(1), index=3)
    assert seg.n_steps == 8 and seg.template == 3
    t = 0.05 * np.arange(8)
    np.testing.assert_allclose(seg.controls[:, 0], -4.0 * np.tanh(3.0 * t / 0.4), atol=1e-12)
    np.testing.assert_allclose(seg.step_costs, [task.step_cost(seg.states[j], seg.controls[j], j)
                                                for j in range(8)], atol=1e-12)


def test_episode_follows_decisions_and_m4_starts_at_last_torque() -> None:
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    ep = run_episode(task, s, FixedSequence(DECISIONS), rng=0)
    assert [p for p, _ in ep.decisions] == [0, 3, 4, 5]
    assert [g.n_steps for g in ep.segments] == [6, 8, 10, 400]
    assert ep.terminated  # m5 ran its 20 s and ended the episode
    m3, m4 = ep.segments[1], ep.segments[2]
    np.testing.assert_array_equal(m4.last_torque, m3.controls[-1])
    assert m4.controls[0, 0] == pytest.approx(m3.controls[-1, 0], abs=1e-12)
    assert ep.states.shape == (425, 2) and ep.controls.shape == (424, 1)
    np.testing.assert_array_equal(ep.states[6], m3.states[0])


def test_max_steps_cuts_the_episode_without_ending_it() -> None:
    task = make_task("pendulum-swingup")
    ep = run_episode(task, swingup_templates(), FixedSequence(DECISIONS), rng=0, max_steps=30)
    assert [g.n_steps for g in ep.segments] == [6, 8, 10, 6]
    assert not ep.terminated


def test_finish_final_lets_the_balancer_run_its_hold_past_the_cap() -> None:
    # "m5 is always the final template and runs for 20 s": chosen at step 24 < 30, it runs its
    # 400 steps and ends the episode; a cap reached before m5 still cuts the peaks
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    ep = run_episode(task, s, FixedSequence(DECISIONS), rng=0, max_steps=30, finish_final=True)
    assert [g.n_steps for g in ep.segments] == [6, 8, 10, 400]
    assert ep.terminated
    cut = run_episode(task, s, FixedSequence(DECISIONS), rng=0, max_steps=20, finish_final=True)
    assert [g.n_steps for g in cut.segments] == [6, 8, 6]
    assert not cut.terminated
    np.testing.assert_array_equal(ep.states[:21], cut.states)


def test_uniform_decider_respects_successors_and_bounds() -> None:
    task = make_task("pendulum-swingup")
    s = swingup_templates(balance_after="peak_ends")
    ep = run_episode(task, s, UniformDecider(s), rng=3, max_steps=600)
    seq = [p for p, _ in ep.decisions]
    assert seq[0] == 0
    for prev, nxt in zip(seq, seq[1:], strict=False):
        assert nxt in s.allowed(prev)
    for p, w in ep.decisions:
        m = s.templates[p]
        assert np.all(w >= m.lower) and np.all(w <= m.upper)


def test_bad_decisions_are_rejected() -> None:
    task = make_task("pendulum-swingup")
    s = swingup_templates()
    with pytest.raises(ConfigError, match="'m1' is not allowed after 'm0'"):
        run_episode(task, s, FixedSequence([(0, [2.0, 4.0, 0.3]), (1, [1.0, 1.0, 0.3])]))
    with pytest.raises(BoundsError, match="outside its bounds"):
        run_episode(task, s, FixedSequence([(0, [9.0, 4.0, 0.3])]))
    with pytest.raises(ConfigError, match="no decision"):
        run_episode(task, s, FixedSequence([]))
    with pytest.raises(ConfigError, match="caps"):
        run_episode(task, s, FixedSequence(DECISIONS), max_steps=0)
