"""``learn_templates`` (the cycles of Sec. 7.5) with a recording learner on the 1-D LQ task.

A stand-in for :class:`SmdpLawer` records each ``decider(observe, explore)``, ``add`` and
``fit`` call; its deciders draw their parameters from the generator they are given. The cycle
is replayed here from :func:`collect_template_transitions` and :func:`run_episode` with the
same seeded generator (data and records compared exactly), and checked against facts by hand:
two transitions per episode (template A for 1 s, then the episode-ending B for 0.5 s, dt 0.1),
the rewards discounted with the default ``beta = 0.2`` (eq. (7.4), 1e-12), the step cap with
and without ``finish_final``, ``return_steps`` and every message in full.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import cast

import numpy as np
import pytest
from value_lq_task import LqTask

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray
from ocskills.learn.value import (
    History,
    SmdpLawer,
    TemplateCycleRecord,
    Transitions,
    collect_template_transitions,
    learn_templates,
)
from ocskills.learn.value.collect import Observation, identity
from ocskills.movement.templates import MotionTemplate, TemplateSet, run_episode
from ocskills.tasks.base import EpisodicTask


@dataclass(frozen=True)
class Hold(MotionTemplate):
    """A constant torque ``w`` for ``seconds``."""

    name: str
    lower: FloatArray
    upper: FloatArray
    seconds: float = 1.0
    ends_episode: bool = False
    parameter_names: tuple[str, ...] = ("w",)

    def torque(self, x: FloatArray, t: float, w: FloatArray, u_last: FloatArray) -> FloatArray:
        """The parameter."""
        return np.asarray(w, dtype=np.float64)

    def duration(self, w: FloatArray) -> float:
        """``seconds``."""
        return self.seconds


TEMPLATES = TemplateSet((Hold("A", np.zeros(1), np.ones(1)),
                         Hold("B", -np.ones(1), np.ones(1), 0.5, True)), 0, {0: (1,), 1: ()})


@dataclass(frozen=True)
class Drawing:
    """A then B, each ``w`` drawn from the episode's generator (B's at ``-0.5`` if greedy)."""

    explore: bool

    def decide(self, x: FloatArray, last_torque: FloatArray, allowed: tuple[int, ...], k: int,
               rng: np.random.Generator) -> tuple[int, FloatArray] | None:
        if k == 0:
            return 0, rng.uniform(0.0, 1.0, 1)
        return 1, rng.uniform(-1.0, 1.0, 1) if self.explore else np.array([-0.5 + rng.random()])


class Recorder:
    """The parts of :class:`SmdpLawer` that ``learn_templates`` uses, recording each call."""

    def __init__(self) -> None:
        self.templates = TEMPLATES
        self.history = History(2, 1)
        self.calls: list[tuple[str, object]] = []
        self.added: list[Transitions] = []

    def decider(self, observe: Observation = identity, explore: bool = True) -> Drawing:
        self.calls.append(("decider", (observe, explore)))
        return Drawing(explore)

    def add(self, data: Transitions) -> None:
        self.calls.append(("add", data.n))
        self.added.append(data)
        self.history.add(data)

    def fit(self) -> None:
        self.calls.append(("fit", len(self.history)))


def _run(rec: Recorder, tasks: EpisodicTask | list[EpisodicTask], cycles: int, n: int,
         **kw: object) -> list[TemplateCycleRecord]:
    return learn_templates(cast(SmdpLawer, rec), tasks, cycles, n, **kw)  # type: ignore[arg-type]


def _fields(data: Transitions) -> list[np.ndarray]:
    return [data.states, data.actions, data.rewards, data.next_states, data.durations,
            data.terminals, data.options]


def test_cycles_replay_collection_fit_and_evaluation_exactly() -> None:
    """2 cycles, 2 tasks, 2 exploring episodes, seed 5, a scaling observation, cap 12 steps
    with finish_final (B runs its 5 steps), the returns of the first 7 steps."""
    tasks: list[EpisodicTask] = [LqTask(), LqTask(r=1.0)]

    def scale(x: FloatArray) -> FloatArray:
        return 2.0 * np.asarray(x, dtype=np.float64)

    rec = Recorder()
    t0 = time.perf_counter()
    records = _run(rec, tasks, 2, 2, observe=scale, max_steps=12, beta=0.5, rng=5,
                   finish_final=True, return_steps=7)
    elapsed = time.perf_counter() - t0
    gen = np.random.default_rng(5)
    expect_added, expect_eps = [], []
    for _ in range(2):
        for t in tasks:
            for n, explore in ((2, True), (1, False)):
                data, _ = collect_template_transitions(t, TEMPLATES, Drawing(explore), n, 0.5,
                                                       gen, scale, 12, True)
                expect_added.append(data)
        expect_eps.append([run_episode(t, TEMPLATES, Drawing(False), gen, max_steps=12,
                                       finish_final=True) for t in tasks])
    assert len(rec.added) == len(expect_added) == 8
    for got, want in zip(rec.added, expect_added, strict=True):
        for a, b in zip(_fields(got), _fields(want), strict=True):
            np.testing.assert_array_equal(a, b)
    per_cycle = ([("decider", (scale, True)), ("add", 4), ("decider", (scale, False)),
                  ("add", 2)] * 2)
    assert rec.calls[:8] == per_cycle
    assert rec.calls[8] == ("fit", 12)
    assert rec.calls[9:11] == [("decider", (scale, False))] * 2  # the greedy evaluations
    assert rec.calls[11:19] == per_cycle and rec.calls[19] == ("fit", 24)
    assert len(rec.calls) == 22
    for c, (r, eps) in enumerate(zip(records, expect_eps, strict=True)):
        assert r.cycle == c and r.n_samples == 12 * (c + 1) and r.n_episodes == 6 * (c + 1)
        returns = tuple(-float(np.sum(e.step_costs[:7])) for e in eps)
        assert r.task_returns == returns and r.greedy_return == float(np.mean(returns))
        assert returns[0] != returns[1]  # the two tasks' costs differ
        assert len(r.task_episodes) == 2 and r.greedy_episode is r.task_episodes[0]
        for got_ep, want_ep in zip(r.task_episodes, eps, strict=True):
            np.testing.assert_array_equal(got_ep.states, want_ep.states)
            np.testing.assert_array_equal(got_ep.controls, want_ep.controls)
            assert got_ep.controls.shape == (15, 1) and got_ep.terminated  # B ran whole
        assert 0.0 <= r.wall_time_s <= elapsed
    # the observation reached the stored states: 2 x_0 = 2 at the fixed start
    np.testing.assert_array_equal(rec.added[0].states[0], [2.0, 0.0])


def test_defaults_beta_observation_cap_and_full_returns() -> None:
    """One cycle of 1 exploring + 1 greedy episode with the defaults: beta = 0.2 in the
    rewards (by hand, 1e-12), observations = states, no cap (15 steps), full returns."""
    rec = Recorder()
    (r,) = _run(rec, LqTask(), 1, 1)
    assert [c[1] for c in rec.calls if c[0] == "decider"] == [
        (identity, True), (identity, False), (identity, False)]
    assert r.cycle == 0 and r.n_samples == 4 and r.n_episodes == 2
    assert len(r.task_returns) == 1 and r.greedy_return == r.task_returns[0]
    ep = r.greedy_episode
    assert ep.controls.shape == (15, 1) and ep.terminated
    assert r.greedy_return == -float(np.sum(ep.step_costs))
    first = rec.added[0]
    np.testing.assert_array_equal(first.states[0], [1.0, 0.0])  # x_0 = 1, no torque yet
    np.testing.assert_array_equal(first.durations, [10, 5])
    np.testing.assert_array_equal(first.terminals, [False, True])
    # r_A = sum_j exp(-0.2 j 0.1) (-0.1 (x_j^2 + 0.1 w^2)), x_{j+1} = x_j + 0.1 w
    w = first.actions[0, 0]
    x, by_hand = 1.0, 0.0
    for j in range(10):
        by_hand -= np.exp(-0.2 * j * 0.1) * 0.1 * (x**2 + 0.1 * w**2)
        x += 0.1 * w
    assert first.rewards[0] == pytest.approx(by_hand, rel=1e-12, abs=1e-12)
    # a cap without finish_final cuts B: 12 steps, not terminated
    rec = Recorder()
    (capped,) = _run(rec, LqTask(), 1, 1, max_steps=12, rng=0)
    assert capped.greedy_episode.controls.shape == (12, 1)
    for data in rec.added:  # the collected episodes are cut too
        np.testing.assert_array_equal(data.durations, [10, 2])
        np.testing.assert_array_equal(data.terminals, [False, False])
    assert not capped.greedy_episode.terminated


def test_collected_template_transitions_replay_the_generator_and_the_caps() -> None:
    """Two episodes from one generator (seed 3): the returns are the undiscounted sums of
    the step costs (negated), the rewards discounted with the default beta = 0.2 (1e-12),
    the observation applied, the cap and finish_final passed to every episode."""
    task = LqTask()
    data, returns = collect_template_transitions(task, TEMPLATES, Drawing(True), 2, rng=3)
    gen = np.random.default_rng(3)
    eps = [run_episode(task, TEMPLATES, Drawing(True), gen) for _ in range(2)]
    assert returns == tuple(-float(np.sum(e.step_costs)) for e in eps)
    assert returns[0] < 0.0 and returns[0] != returns[1]
    np.testing.assert_array_equal(data.actions[:, 0], [w for e in eps for _, w0 in e.decisions
                                                       for w in w0])
    k = np.arange(5)
    costs = eps[1].segments[1].step_costs
    assert data.rewards[3] == pytest.approx(-float(np.sum(np.exp(-0.2 * 0.1 * k) * costs)),
                                            rel=1e-12, abs=1e-12)
    np.testing.assert_array_equal(data.durations, [10, 5, 10, 5])

    def shift(x: FloatArray) -> FloatArray:
        return np.asarray(x, dtype=np.float64) + 10.0

    cut, _ = collect_template_transitions(task, TEMPLATES, Drawing(True), 1, 0.2, 3, shift,
                                          max_steps=12)
    np.testing.assert_array_equal(cut.durations, [10, 2])
    ref = run_episode(task, TEMPLATES, Drawing(True), np.random.default_rng(3), max_steps=12)
    np.testing.assert_array_equal(cut.states[:, 0], [s.states[0, 0] + 10.0 for s in ref.segments])
    np.testing.assert_array_equal(cut.next_states[:, 0],
                                  [s.states[-1, 0] + 10.0 for s in ref.segments])
    assert cut.states[0, 0] == 11.0  # x_0 = 1, shifted
    whole, _ = collect_template_transitions(task, TEMPLATES, Drawing(True), 1, 0.2, 3, shift,
                                            max_steps=12, finish_final=True)
    np.testing.assert_array_equal(whole.durations, [10, 5])
    with pytest.raises(ConfigError, match=r"^n_episodes must be >= 1, got 0$"):
        collect_template_transitions(task, TEMPLATES, Drawing(True), 0)


def test_messages_in_full() -> None:
    for cycles, n, tasks, shown in ((0, 1, LqTask(), "0, 1, 1"), (1, 0, LqTask(), "1, 0, 1"),
                                    (1, 1, [], "1, 1, 0")):
        with pytest.raises(ConfigError, match=rf"^need cycles >= 1, n_explore >= 1 and a task, "
                                              rf"got {shown} tasks$"):
            _run(Recorder(), tasks, cycles, n)
    (r,) = _run(Recorder(), [LqTask()], 1, 1, rng=0)  # one task in a list is valid
    assert r.n_episodes == 2
