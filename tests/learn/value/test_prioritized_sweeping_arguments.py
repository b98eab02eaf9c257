"""Prioritized sweeping (Sec. 3.5 baseline): backups, priorities, grid, episodes, messages.

The model's ``Q(s, a) = R_hat + gamma sum_s' P_hat V(s')`` by hand on a few observations, the
priority ``P_hat(s | p, a) |Delta|`` ordering the queue (and ``theta`` as a strict bound), the
grid's cells at both clips, the held-action episode against a hand-made roll-out on the 1-D LQ
task, and every message in full. Deterministic (no random numbers) unless a seed is named;
values to round-off (1e-12) or exact where both sides do the same arithmetic.
"""

from __future__ import annotations

import numpy as np
import pytest
from value_lq_task import LqTask

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.graphs.environment import Traversal
from ocskills.learn.value.prioritized_sweeping import (
    Grid,
    GridAgent,
    HeldActionAgent,
    PrioritizedSweeping,
    grid_actions,
    held_action_episode,
)


def test_q_values_are_the_learned_model_backup() -> None:
    # 3 visits of (0, 0): rewards -1, -3, -2 to states 1, 2 and a terminal (V = 0 there), so
    # Q(0, 0) = -2 + gamma (V(1) + V(2) + 0) / 3 with V(1) = V(2) = -10 (never backed up);
    # the untried action keeps the optimistic -10
    ps = PrioritizedSweeping(3, 2, gamma=0.5, optimistic_value=-10.0)
    for r, s2 in ((-1.0, 1), (-3.0, 2), (-2.0, None)):
        ps.observe(0, 0, r, s2)
    q = ps.q_values(0)
    assert q[0] == pytest.approx(-2.0 + 0.5 * (-20.0) / 3.0, abs=1e-12) and q[1] == -10.0
    assert ps.values[0] == pytest.approx(q[0], abs=1e-12)
    np.testing.assert_array_equal(ps.values[1:], [-10.0, -10.0])
    np.testing.assert_array_equal(ps.counts, [[3.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(ps.terminal_counts[0], [1.0, 0.0])
    assert ps.next_counts[(0, 0)] == {1: 1.0, 2: 1.0}
    assert ps.preds[1] == {(0, 0)} and ps.preds[2] == {(0, 0)}


def _two_predecessors(theta: float) -> PrioritizedSweeping:
    """State 3 has the predecessors 1 (P_hat = 1/2, the other half to 0) and 2 (P_hat = 1).

    Then 3 is observed terminal with reward -4: ``Delta = 4`` gives the priorities 2 and 4.
    """
    ps = PrioritizedSweeping(4, 1, gamma=1.0, optimistic_value=0.0, n_backups=1, theta=theta)
    ps.observe(1, 0, 0.0, 3)
    ps.observe(1, 0, 0.0, 0)
    ps.observe(2, 0, 0.0, 3)
    ps.observe(3, 0, -4.0, None)  # backs up 3, then sweeps one state: the top priority
    return ps


def test_the_highest_priority_is_backed_up_first() -> None:
    ps = _two_predecessors(theta=1e-6)
    # priority 4 of state 2 beats 2 of state 1 (a priority without P_hat would tie at 4 and
    # pop the smaller index 1 first)
    np.testing.assert_array_equal(ps.values, [0.0, 0.0, -4.0, -4.0])
    assert ps.sweep() == 1  # n_backups = 1 per sweep
    np.testing.assert_array_equal(ps.values, [0.0, -2.0, -4.0, -4.0])  # (0 + V(3) + V(0)) / 2
    assert ps.sweep(5) == 0 and ps.sweep(0) == 0


def test_theta_is_a_strict_bound_on_the_queued_priorities() -> None:
    ps = _two_predecessors(theta=2.0)  # state 1's priority 2 is not above theta: never queued
    assert ps.sweep(10) == 0
    np.testing.assert_array_equal(ps.values, [0.0, 0.0, -4.0, -4.0])
    ps = _two_predecessors(theta=1.999)
    assert ps.sweep(10) == 1 and ps.values[1] == -2.0


def test_greedy_breaks_ties_at_random_among_the_best() -> None:
    # Q(0, .) = [-1, -1, -1 - 1e-9, 0 untried]: with optimistic -5 the untried one is worst
    ps = PrioritizedSweeping(2, 4, gamma=1.0, optimistic_value=-5.0)
    for a, r in ((0, -1.0), (1, -1.0), (2, -1.0 - 1e-9)):
        ps.observe(0, a, r, None)
    rng = np.random.default_rng(0)
    picks = [ps.greedy(0, rng) for _ in range(10)]  # the ties drawn by the generator
    gen = np.random.default_rng(0)
    assert picks == [int(gen.choice([0, 1])) for _ in range(10)] and set(picks) == {0, 1}
    # ties of large values: max - 1e-12 rounds to max (no tie may be lost to round-off)
    big = PrioritizedSweeping(1, 2, gamma=1.0, optimistic_value=-5.0)
    big.observe(0, 0, 1e6, None)
    big.observe(0, 1, 1e6, None)
    assert {big.greedy(0, rng) for _ in range(20)} == {0, 1}  # seed 0


def test_defaults_and_messages() -> None:
    ps = PrioritizedSweeping(2, 3)
    assert (ps.gamma, ps.optimistic_value, ps.n_backups, ps.theta) == (0.99, 0.0, 50, 1e-6)
    np.testing.assert_array_equal(ps.values, [0.0, 0.0])
    assert ps.counts.shape == ps.reward_sum.shape == ps.terminal_counts.shape == (2, 3)
    PrioritizedSweeping(1, 1, gamma=1.0, n_backups=1)  # the boundaries are valid
    for bad in ((0, 1, {}), (1, 0, {}), (1, 1, {"n_backups": 0})):
        with pytest.raises(ConfigError,
                           match=r"^n_states, n_actions and n_backups must be >= 1$"):
            PrioritizedSweeping(bad[0], bad[1], **bad[2])
    for gamma, theta in ((0.0, 1e-6), (1.5, 1e-6), (0.9, 0.0)):
        with pytest.raises(ConfigError, match=rf"^need gamma in \(0, 1\] and theta > 0, got "
                                              rf"{gamma}, {theta}$"):
            PrioritizedSweeping(2, 2, gamma=gamma, theta=theta)
    for s, a in ((-1, 0), (2, 0), (0, -1), (0, 3)):
        with pytest.raises(ConfigError, match=rf"^state {s} or action {a} outside the tables$"):
            ps.observe(s, a, 0.0, None)
    ps.observe(1, 2, 0.0, None)  # the last state and action are inside


def test_grid_cells_clip_at_both_ends() -> None:
    g = Grid(np.array([-1.0, 0.0]), np.array([1.0, 2.0]), (4, 2))
    assert g.shape == (4, 2) and g.n_cells == 8
    np.testing.assert_array_equal(g.lower, [-1.0, 0.0])
    assert g.index(np.array([-5.0, -5.0])) == 0  # below the box: the first cell
    assert g.index(np.array([5.0, 5.0])) == 7  # above: the last
    assert g.index(np.array([-0.51, 0.99])) == 0  # floor, not round: cell (0, 0)
    assert g.index(np.array([-0.49, 1.01])) == 3  # cell (1, 1)
    assert Grid(np.zeros(2), np.ones(2), (1, 3)).n_cells == 3  # one cell along an axis
    with pytest.raises(ShapeError, match=r"^state must have shape \(2,\), got shape \(3,\)$"):
        g.index(np.zeros(3))
    with pytest.raises(BoundsError, match=r"^grid: lower bound 1 > upper bound 0 at index 0; "):
        Grid(np.ones(1), np.zeros(1), (3,))
    with pytest.raises(ConfigError, match=r"^grid box must be finite and non-empty, got "
                                          r"\[\[0\. 0\.\], \[ 1\. inf\]\]$"):
        Grid(np.zeros(2), np.array([1.0, np.inf]), (3, 3))
    with pytest.raises(ConfigError, match=r"^grid shape must have 2 entries >= 1, got \(3,\)$"):
        Grid(np.zeros(2), np.ones(2), (3,))
    with pytest.raises(ConfigError, match=r"^grid box must be finite and non-empty, got "
                                          r"\[\[  0\. -inf\], \[1\. 1\.\]\]$"):
        Grid(np.array([0.0, -np.inf]), np.ones(2), (3, 3))


def test_grid_actions_levels() -> None:
    np.testing.assert_array_equal(grid_actions(-np.ones(1), np.ones(1)), [[-1.0], [1.0]])
    corners = grid_actions(np.zeros(2), np.ones(2), levels=2)  # the centre is no grid point
    np.testing.assert_array_equal(corners, [[0, 0], [0, 1], [1, 0], [1, 1]])
    assert grid_actions(-np.ones(2), np.ones(2), levels=5).shape == (24, 2)
    with pytest.raises(ConfigError, match=r"^levels must be >= 2, got 1$"):
        grid_actions(np.zeros(1), np.ones(1), levels=1)


def _rollout(x: float, controls: list[float]) -> tuple[float, float]:
    """The LQ task by hand: ``x' = x + 0.1 u``, reward ``-0.1 (x^2 + 0.1 u^2)``."""
    total = 0.0
    for u in controls:
        total -= 0.1 * (x**2 + 0.1 * u**2)
        x += 0.1 * u
    return x, total


def test_held_action_episode_holds_each_action_to_the_horizon() -> None:
    # horizon 5, actions held 2 steps: choices at steps 0, 2, 4 (the last held 1 step)
    task = LqTask(horizon_steps=5)
    actions = np.array([[1.0], [-2.0]])
    seen: list[tuple[float, int, Traversal]] = []
    order = iter([0, 1, 0])
    total, done = held_action_episode(task, np.ones(1), actions, 2, lambda x: next(order),
                                      lambda x, a, t: seen.append((float(x[0]), a, t)))
    x_end, expect = _rollout(1.0, [1.0, 1.0, -2.0, -2.0, 1.0])
    assert not done and total == pytest.approx(expect, abs=1e-12)
    assert [a for _, a, _ in seen] == [0, 1, 0]
    assert [t.time for _, _, t in seen] == pytest.approx([0.2, 0.2, 0.1], abs=1e-12)
    assert [x for x, _, _ in seen] == pytest.approx([1.0, 1.2, 0.8], abs=1e-12)
    assert seen[-1][2].final_state[0] == pytest.approx(x_end, abs=1e-12)
    # one step per action: exactly ``horizon`` choices
    calls: list[int] = []
    total, done = held_action_episode(LqTask(horizon_steps=3), np.ones(1), actions, 1,
                                      lambda x: 1, lambda x, a, t: calls.append(a))
    assert calls == [1, 1, 1] and not done
    assert total == pytest.approx(_rollout(1.0, [-2.0] * 3)[1], abs=1e-12)


class _Ends(LqTask):
    def terminated(self, x: FloatArray) -> bool:
        return bool(x[0] > 1.15)


def test_held_action_episode_stops_at_termination() -> None:
    calls: list[int] = []
    total, done = held_action_episode(_Ends(horizon_steps=10), np.ones(1), np.array([[1.0]]),
                                      1, lambda x: 0, lambda x, a, t: calls.append(a))
    assert done and calls == [0, 0]  # 1 -> 1.1 -> 1.2 (terminal)
    assert total == pytest.approx(_rollout(1.0, [1.0, 1.0])[1], abs=1e-12)


class _Counting(HeldActionAgent):
    """Greedy action 0; records what it learns from."""

    def __init__(self, epsilon: float, rng: int) -> None:
        super().__init__(LqTask(horizon_steps=4), np.array([[1.0], [-1.0], [0.0]]), 2, epsilon,
                         rng)
        self.learned: list[int] = []

    def greedy_action(self, x: FloatArray) -> int:
        return 0

    def learn_from(self, x: FloatArray, a: int, trav: Traversal) -> None:
        self.learned.append(a)


def test_held_action_agent_trains_explores_and_evaluates() -> None:
    greedy = _Counting(epsilon=0.0, rng=0)
    greedy.train(0.5)  # 0.4 s of interaction per episode: 2 episodes reach 0.5 s
    assert greedy.training_time == pytest.approx(0.8, abs=1e-12)
    assert greedy.learned == [0, 0, 0, 0]
    ret, done = greedy.evaluate()  # no learning, no training time
    assert greedy.learned == [0] * 4 and greedy.training_time == pytest.approx(0.8, abs=1e-12)
    assert not done and ret == pytest.approx(_rollout(1.0, [1.0] * 4)[1], abs=1e-12)
    explorer = _Counting(epsilon=1.0, rng=3)  # always random: one uniform, then the index
    explorer.train(10.0, max_episodes=5)
    gen = np.random.default_rng(3)
    assert explorer.learned == [(gen.random(), int(gen.integers(3)))[1] for _ in range(10)]
    assert len(set(explorer.learned)) > 1
    ret, _ = explorer.evaluate()  # greedy (action 0) although epsilon = 1
    assert ret == pytest.approx(_rollout(1.0, [1.0] * 4)[1], abs=1e-12)
    one = GridAgent(LqTask(), Grid(-np.ones(1), np.ones(1), (3,)), np.ones((1, 1)))
    assert one.actions.shape == (1, 1) and one.action_steps == 1 and one.epsilon == 0.05
    assert (one.ps.gamma, one.ps.optimistic_value, one.ps.n_backups, one.ps.theta) == (
        0.99, 0.0, 50, 1e-6)
    seeded = GridAgent(LqTask(), Grid(-np.ones(1), np.ones(1), (3,)), np.ones((1, 1)), rng=5)
    assert seeded.rng.random() == np.random.default_rng(5).random()
    with pytest.raises(ShapeError, match=r"^actions must have shape \(any, 1\), got shape "
                                         r"\(3, 2\)$"):
        GridAgent(LqTask(), Grid(-np.ones(1), np.ones(1), (3,)), np.zeros((3, 2)))
    assert explorer.training_time == pytest.approx(2.0, abs=1e-12)
    for eps, steps, acts in ((1.5, 2, 3), (-0.1, 2, 3), (0.5, 0, 3), (0.5, 2, 0)):
        with pytest.raises(ConfigError, match=r"^need >= 1 action, action_steps >= 1 and "
                                              r"epsilon in \[0, 1\]$"):
            GridAgent(LqTask(), Grid(-np.ones(1), np.ones(1), (3,)), np.zeros((acts, 1)),
                      action_steps=steps, epsilon=eps)


def test_grid_agent_learns_the_model_of_its_cells() -> None:
    # one step from x = 1 (cell 2 of 3 on [-1.5, 1.5]) with u = -2: x' = 0.8 (cell 2 again)
    task = LqTask(horizon_steps=1)
    agent = GridAgent(task, Grid(-1.5 * np.ones(1), 1.5 * np.ones(1), (3,)),
                      np.array([[-2.0], [2.0]]), rng=0, gamma=0.5, optimistic_value=-7.0,
                      n_backups=3, theta=0.25)
    assert (agent.ps.gamma, agent.ps.optimistic_value, agent.ps.n_backups, agent.ps.theta) == (
        0.5, -7.0, 3, 0.25)
    assert agent.ps.n_states == 3 and agent.ps.n_actions == 2
    assert agent.greedy_action(np.ones(1)) in (0, 1)
    agent.learn_from(np.ones(1), 0, Traversal(np.array([0.8]), -0.5, 0.1, False))
    assert agent.ps.next_counts[(2, 0)] == {2: 1.0}
    agent.learn_from(np.zeros(1), 1, Traversal(np.array([0.2]), -1.0, 0.1, True))
    assert agent.ps.terminal_counts[1, 1] == 1.0 and agent.ps.next_counts[(1, 1)] == {}
    assert agent.greedy_action(np.zeros(1)) == 1  # Q(1, 1) = -1 beats the optimistic -7


def test_grid_actions_leave_out_the_centre_of_an_asymmetric_box() -> None:
    # [0, 2] x [1, 2] on 3 levels: the centre (1, 1.5) is the only point left out (a centre
    # at 1.5 (lo + hi) or a distance |a + c| would keep all 9)
    acts = grid_actions(np.array([0.0, 1.0]), np.array([2.0, 2.0]))
    expect = [[a, b] for a in (0.0, 1.0, 2.0) for b in (1.0, 1.5, 2.0) if (a, b) != (1.0, 1.5)]
    np.testing.assert_array_equal(acts, expect)
    with pytest.raises(BoundsError, match=r"^control: lower bound 1 > upper bound 0 at index 0; "
                                          r"each lower bound must not exceed its upper bound$"):
        grid_actions(np.ones(1), np.zeros(1))


class _Starts(_Counting):
    """A random start drawn from the agent's generator; records the states it learns from."""

    def __init__(self, rng: int) -> None:
        super().__init__(0.0, rng)
        self.task = LqTask(horizon_steps=2, random_start=True)
        self.seen: list[float] = []

    def learn_from(self, x: FloatArray, a: int, trav: Traversal) -> None:
        self.seen.append(float(x[0]))


def test_episodes_start_from_the_agents_generator_and_train_stops_at_the_time() -> None:
    agent = _Starts(rng=8)
    agent.run_episode()
    gen = np.random.default_rng(8)  # x_0 ~ U(-1, 1) first, then one uniform per choice
    assert agent.seen == [float(gen.uniform(-1.0, 1.0, 1)[0])]
    # training stops once training_time >= until_time (exact sums of 0.5 s episodes)
    counter = _Counting(epsilon=0.0, rng=0)
    calls: list[bool] = []

    def half_second(learn: bool = True) -> tuple[float, bool]:
        calls.append(learn)
        counter.training_time += 0.5
        return 0.0, False

    counter.run_episode = half_second  # type: ignore[method-assign]
    counter.train(1.0)
    assert calls == [True, True] and counter.training_time == 1.0
    # the default cap: 100 000 episodes that add no time
    idle = _Counting(epsilon=0.0, rng=0)
    n = [0]

    def no_time(learn: bool = True) -> tuple[float, bool]:
        n[0] += 1
        return 0.0, False

    idle.run_episode = no_time  # type: ignore[method-assign]
    idle.train(1.0)
    assert n[0] == 100_000


def test_sweep_counts_its_backups_and_terminal_visits_are_counted() -> None:
    # states 1, 2, 4 each lead to 3; 3 is observed terminal with reward -4 (Delta = 4): three
    # predecessors of priority 4 are queued, observe's sweep (n_backups = 1) does one, the
    # next sweep the other two
    ps = PrioritizedSweeping(5, 1, gamma=1.0, n_backups=1)
    for p in (1, 2, 4):
        ps.observe(p, 0, 0.0, 3)
    ps.observe(3, 0, -4.0, None)
    assert ps.sweep(5) == 2 and ps.sweep(5) == 0
    np.testing.assert_array_equal(ps.values, [0.0, -4.0, -4.0, -4.0, -4.0])
    ps.observe(3, 0, -4.0, None)  # a second terminal visit
    np.testing.assert_array_equal(ps.terminal_counts[:, 0], [0.0, 0.0, 0.0, 2.0, 0.0])
