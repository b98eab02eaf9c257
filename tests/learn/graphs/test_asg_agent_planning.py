"""The graph agent's construction, planning and action choice on hand-built graphs
(thesis Sec. 3.2.1-3.2.2).

Values of value iteration by hand on a 3-node chain ``x^S -> a -> x^G`` (``r^goal = 10``),
episodes on the static puddle world without puddles (``dt = 0.05`` s, reward ``-dt`` per step)
with the straight-line controller. Exact comparisons or 1e-12; seed 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.graphs import GOAL, START, AsgConfig, GraphAgent
from ocskills.learn.graphs.agent import default_goal, state_check
from ocskills.learn.graphs.exploration import Candidate
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld


@dataclass(eq=False)
class RightWall(StaticPuddleWorld):
    """The empty world whose right part ``x > 0.5`` is an obstacle."""

    def in_collision(self, x: FloatArray) -> bool:
        return bool(x[0] > 0.5)


@dataclass(eq=False)
class WithGoalState(StaticPuddleWorld):
    """The empty world with a ``goal_state`` that differs from its goal disc's center."""

    goal_state: tuple[float, float] = (0.25, 0.75)


@dataclass(eq=False)
class RandomStart(StaticPuddleWorld):
    """The empty world whose episodes start at a random point of [0.2, 0.4]^2."""

    def initial_state(self, rng: np.random.Generator,
                      context: FloatArray | None = None) -> FloatArray:
        return rng.uniform(0.2, 0.4, 2)


def _task(**kw: Any) -> StaticPuddleWorld:
    return make_task("puddle-static", puddles=(), **kw)


def _agent(task: StaticPuddleWorld | None = None, max_steps: int = 1000,
           **cfg: Any) -> GraphAgent:
    task = _task() if task is None else task
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt, max_steps),
                       AsgConfig(**cfg), rng=0)
    agent.queue.items.clear()
    agent._dirty = True
    return agent


# -- construction ----------------------------------------------------------------------------
def test_defaults_of_a_new_agent() -> None:
    task = _task()
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), rng=0)
    assert agent.config == AsgConfig()
    np.testing.assert_array_equal(agent.start, [0.1, 0.1])
    np.testing.assert_array_equal(agent.goal, [0.9, 0.9])
    np.testing.assert_array_equal(agent.graph.states, [[0.1, 0.1], [0.9, 0.9]])
    np.testing.assert_array_equal(agent.graph.scale, [1.0, 1.0])
    assert (agent.phase, agent.level, agent._level_since, agent.training_time) == (
        "explore", 0, 0.0, 0.0)
    assert agent.exploration_end is None and agent.goal_reached is False
    assert agent.episodes == [] and agent.n_traversals == 0
    assert agent.theta == 0.08 and agent._steps() == 4


def test_start_goal_scale_and_seed_are_used() -> None:
    task = _task()
    ctrl = StraightLineController(np.ones(2), task.dt)
    agent = GraphAgent(task, ctrl, start=np.array([0.25, 0.5]), goal=np.array([0.5, 0.25]),
                       scale=np.array([1.0, 2.0]), rng=3)
    np.testing.assert_array_equal(agent.graph.states, [[0.25, 0.5], [0.5, 0.25]])
    np.testing.assert_array_equal(agent.graph.scale, [1.0, 2.0])
    twin = GraphAgent(task, ctrl, start=np.array([0.25, 0.5]), rng=3)
    other = GraphAgent(task, ctrl, start=np.array([0.25, 0.5]), rng=4)
    states = [np.array([c.state for c in a.queue.items]) for a in (agent, twin, other)]
    np.testing.assert_array_equal(states[0], states[1])  # the same seed, the same laws
    assert states[0].shape != states[2].shape or not np.array_equal(states[0], states[2])
    goal_state = GraphAgent(WithGoalState(puddles=()), ctrl, rng=0)
    np.testing.assert_array_equal(goal_state.goal, [0.25, 0.75])  # goal_state before goal
    drawn = GraphAgent(RandomStart(puddles=()), ctrl, rng=5)  # x^S from the agent's seed
    np.testing.assert_array_equal(drawn.start, np.random.default_rng(5).uniform(0.2, 0.4, 2))
    with pytest.raises(ShapeError, match=r"^start must have shape \(2,\), got shape \(3,\)$"):
        GraphAgent(task, ctrl, start=np.full(3, 0.5))


def test_the_controller_time_step_must_be_the_tasks() -> None:
    task = _task()
    GraphAgent(task, StraightLineController(np.ones(2), 0.05 + 1e-13), rng=0)  # round-off
    with pytest.raises(ConfigError, match=r"^controller dt 0\.05000000001\d* differs from "
                       r"task dt 0\.05$"):
        GraphAgent(task, StraightLineController(np.ones(2), 0.05 + 1e-11), rng=0)


def test_state_check_refuses_states_in_an_obstacle() -> None:
    task = RightWall(puddles=())
    np.testing.assert_array_equal(state_check(task, "start", np.array([0.5, 0.5])), [0.5, 0.5])
    with pytest.raises(ConfigError, match=r"^goal \[0\.75 0\.5 \] lies inside an obstacle of "
                       r"task 'puddle-static'$"):
        state_check(task, "goal", np.array([0.75, 0.5]))
    with pytest.raises(ConfigError, match=r"^start \[0\.9 0\.9\] lies inside an obstacle"):
        GraphAgent(task, StraightLineController(np.ones(2), task.dt),
                   start=np.array([0.9, 0.9]), goal=np.array([0.1, 0.1]))
    with pytest.raises(ConfigError, match=r"^goal \[0\.9 0\.9\] lies inside an obstacle"):
        GraphAgent(task, StraightLineController(np.ones(2), task.dt))


def test_default_goal_needs_a_full_state() -> None:
    g = default_goal(_task())
    assert g.dtype == np.float64 and g.tolist() == [0.9, 0.9]
    assert default_goal(WithGoalState(puddles=(), goal_state=(1, 0))).dtype == np.float64
    task = WithGoalState(puddles=())
    object.__setattr__(task, "goal_state", (0.5,))  # not a state: falls back to goal
    assert default_goal(task).tolist() == [0.9, 0.9]
    object.__setattr__(task, "goal", (0.5, 0.5, 0.5))
    with pytest.raises(ConfigError, match=r"^task 'puddle-static' has no goal state of size 2; "
                       r"pass goal=$"):
        default_goal(task)


# -- planning --------------------------------------------------------------------------------
def _chain(agent: GraphAgent) -> tuple[int, int, int]:
    """x^S -(-1, 1 s)-> a -(-2, 0.5 s)-> x^G, after a deleted edge 0 (live != slot index)."""
    g = agent.graph
    a = g.add_node(np.array([0.5, 0.5]))
    g.delete_edge(g.add_edge(START, GOAL, 0.8, -0.8, 0.1))
    e1 = g.add_edge(START, a, 1.0, -1.0, 0.1)
    e2 = g.add_edge(a, GOAL, 0.5, -2.0, 0.1)
    agent._dirty = True
    return a, e1, e2


@pytest.mark.parametrize(("mode", "v_a", "v_s"), [
    ("edge", -2 + 0.5 * 10, -1 + 0.5 * (-2 + 0.5 * 10)),
    ("time", -2 + 0.5**0.5 * 10, -1 + 0.5 * (-2 + 0.5**0.5 * 10)),
])
def test_values_and_actions_on_a_chain(mode: str, v_a: float, v_s: float) -> None:
    agent = _agent(gamma=0.5, discount_mode=mode)
    a, e1, e2 = _chain(agent)
    res = agent.plan()
    assert isinstance(res.iterations, int) and res.iterations >= 1
    np.testing.assert_allclose(res.values, [v_s, 10.0, v_a], atol=1e-12)
    assert res.action.tolist() == [e1, -1, e2]
    assert agent.best_path_value == pytest.approx(v_s, abs=1e-12)
    # R^S: the reversed graph from x^S (value 0) with the same discounts
    gamma_a = 0.5 if mode == "edge" else 0.5**0.5
    rs = agent._solve(reverse=True).values
    np.testing.assert_allclose(rs, [0.0, -2.0 + gamma_a * -1.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(agent._discount(np.array([1.0, 0.5, 2.0])),
                               [0.5, 0.5, 0.5] if mode == "edge" else [0.5, 0.5**0.5, 0.25],
                               atol=1e-15)


def test_exploration_edges_are_the_k_best_candidates() -> None:
    # candidates at a worth rho = 9.5 and 9.75, and one at b (reached from x^S with -5, no
    # path on) worth 9.0; ranked by R^S + rho: 8.5, 8.75, 4.0. With k_best = 2 the first two
    # are exploration edges (1 then 0) and b has no action
    agent = _agent(k_best=2)
    a, e1, e2 = _chain(agent)
    b = agent.graph.add_node(np.array([0.2, 0.5]))
    agent.graph.add_edge(START, b, 0.5, -5.0, 0.1)
    for parent, rho in ((a, 9.5), (a, 9.75), (b, 9.0)):
        agent.queue.items.append(Candidate(np.array([0.3, 0.3]), parent, np.zeros((1, 2)),
                                           0.0, rho))
    agent._dirty = True
    res = agent.plan()
    assert agent._exits.tolist() == [1, 0]
    assert res.action[a] == -2 and res.action[START] == e1 and res.action[b] == -1
    np.testing.assert_allclose(res.values[[START, a]], [-1 + 9.75, 9.75], atol=1e-12)
    assert agent._real is not None and agent._real.action[a] == e2  # the real values
    assert agent.plan() is res  # unchanged graph: not re-planned
    agent.config = AsgConfig(k_best=3)
    agent._dirty = True
    assert agent.plan().action[b] == -4  # now b's candidate is exploration edge 2
    agent.phase = "refine"
    agent._dirty = True
    assert agent.plan().action[a] == e2 and agent._exits.size == 0


def test_prior_reward_and_direct_plan_to_the_goal() -> None:
    agent = _agent(time_reward=2.0, goal_reward=5.0)
    plan = agent.controller.plan(np.array([0.1, 0.1]), np.array([0.5, 0.3]))
    assert plan is not None and agent.prior_reward(plan) == pytest.approx(-2.0 * 0.4, abs=1e-12)
    assert agent._direct_to_goal(np.array([0.5, 0.3])) == pytest.approx(
        -2.0 * 0.6 + 5.0, abs=1e-12)
    short = _agent(max_steps=3)
    assert short._direct_to_goal(np.array([0.5, 0.3])) == -math.inf


# -- choosing and episodes -------------------------------------------------------------------
def test_greedy_choice_uses_the_real_edges_and_exploration_ignores_epsilon() -> None:
    agent = _agent(epsilon=1.0)
    a, e1, e2 = _chain(agent)
    agent.queue.items.append(Candidate(np.array([0.3, 0.3]), START, np.zeros((1, 2)), 0.0, 20.0))
    assert agent._choose(START, greedy=False) == -2  # the exploration edge, no epsilon
    assert agent._choose(START, greedy=True) == e1
    agent.phase, agent._dirty = "refine", True
    agent.config = AsgConfig(epsilon=0.0)
    assert agent._choose(START, greedy=False) == e1
    assert agent._choose(GOAL, greedy=False) == -1  # epsilon 0: no random action
    agent.config = AsgConfig(epsilon=1.0)
    assert agent._choose(GOAL, greedy=False) == -1  # no out-edge to pick at random


def test_a_greedy_episode_without_an_action_holds_still_to_the_horizon() -> None:
    agent = _agent(_task(horizon_steps=40))
    ep = agent.run_episode(greedy=True)
    assert ep.reward == pytest.approx(-40 * 0.05, abs=1e-12) and not ep.reached_goal
    assert ep.time == pytest.approx(2.0, abs=1e-12) and agent.episodes == [ep]
    assert agent.n_traversals == 1 and not agent.goal_reached
    idle = _agent()
    ep = idle.run_episode()  # not greedy: no action ends the episode at once
    assert ep == (0.0, 0.0, False, 0.0) and idle.n_traversals == 0


def test_a_greedy_episode_that_holds_still_in_the_goal_reaches_it() -> None:
    task = _task()
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt),
                       start=np.array([0.9, 0.87]), rng=0)  # inside the goal disc, 0.03 away
    agent.queue.items.clear()
    agent._dirty = True
    ep = agent.run_episode(greedy=True)
    assert ep.reached_goal and agent.goal_reached
    assert ep.time == pytest.approx(0.05, abs=1e-12)  # one step, then terminated


def test_an_episode_follows_the_path_to_the_goal() -> None:
    agent = _agent()
    g = agent.graph
    a = g.add_node(np.array([0.5, 0.5]))
    e1 = g.add_edge(START, a, 0.4, -0.4, 0.1)
    e2 = g.add_edge(a, GOAL, 0.4, -0.4, 0.1)
    agent._dirty = True
    ep = agent.run_episode()
    assert ep.reached_goal and agent.goal_reached and agent.episodes == [ep]
    # 8 steps of u = (1, 1) to a, then 8 more: the last one enters the goal disc
    assert ep.reward == pytest.approx(-0.05 * 16, abs=1e-12)
    assert ep.time == pytest.approx(0.8, abs=1e-12) and ep.training_time == ep.time
    assert g.visited[e1] and g.visited[e2] and g.n_edges == 2  # a -> x^G is that edge
    assert agent.n_traversals == 2


@pytest.mark.parametrize("horizon", [9, 10])
def test_episodes_are_bounded_by_the_horizon_and_the_edge_count(horizon: int) -> None:
    # 8 steps to a, the remaining 1 or 2 towards x^G (cut: the edge is kept), then no more
    agent = _agent(_task(horizon_steps=horizon))
    g = agent.graph
    a = g.add_node(np.array([0.5, 0.5]))
    g.add_edge(START, a, 0.4, -0.4, 0.1)
    e2 = g.add_edge(a, GOAL, 0.4, -0.4, 0.1)
    agent._dirty = True
    ep = agent.run_episode()
    assert not ep.reached_goal and ep.time == pytest.approx(0.05 * horizon, abs=1e-12)
    assert g.alive[e2] and agent.n_traversals == 2
    one = _agent(max_episode_edges=1)
    h = one.graph
    b = h.add_node(np.array([0.5, 0.5]))
    h.add_edge(START, b, 0.4, -0.4, 0.1)
    h.add_edge(b, GOAL, 0.4, -0.4, 0.1)
    one._dirty = True
    ep = one.run_episode()
    assert not ep.reached_goal and ep.time == pytest.approx(0.4, abs=1e-12)


def test_an_edge_without_a_plan_costs_one_step_of_the_horizon() -> None:
    # three edges from x^S beyond the controller's 3 steps, horizon 2: each failed plan counts
    # one step, so two are tried (and deleted) before the episode ends
    agent = _agent(_task(horizon_steps=2), max_steps=3)
    g = agent.graph
    edges = [g.add_edge(START, g.add_node(np.array(x)), 0.5, r, 0.1)
             for x, r in (([0.5, 0.5], -0.3), ([0.6, 0.5], -0.4), ([0.5, 0.6], -0.5))]
    for e, k in zip(edges, range(2, 5), strict=True):
        g.add_edge(k, GOAL, 0.4, -0.4, 0.1)
        assert g.src[e] == START
    agent._dirty = True
    ep = agent.run_episode()
    assert [bool(g.alive[e]) for e in edges] == [False, False, True]
    assert ep.time == 0.0 and agent.n_traversals == 0


def test_an_exploration_edge_is_cut_by_the_horizon_and_episodes_time_themselves() -> None:
    # horizon 5: the candidate's 8 steps of u = (1, 0) are cut after 5, at (0.35, 0.1)
    agent = _agent(_task(horizon_steps=5))
    agent.queue.items.append(Candidate(np.array([0.5, 0.1]), START, np.tile([1.0, 0.0], (8, 1)),
                                       -0.4, 9.0))
    agent._dirty = True
    ep = agent.run_episode()
    assert ep.time == pytest.approx(0.25, abs=1e-12) and agent.n_traversals == 1
    np.testing.assert_allclose(agent.graph.states[2], [0.35, 0.1], atol=1e-12)
    # a second episode: its time is its own, its training_time the total
    agent.queue.items.clear()
    agent._dirty = True
    second = agent.run_episode(greedy=True)  # no action: holds still for the 5 steps
    assert second.time == pytest.approx(0.25, abs=1e-12)
    assert second.training_time == pytest.approx(0.5, abs=1e-12) == agent.training_time


def test_a_greedy_episode_adds_the_hold_still_reward_to_the_edges_before() -> None:
    # x^S -> a = (0.3, 0.1) (4 steps, -0.2), a -> x^G has no plan (16 steps > 8): deleted, one
    # horizon step; then a has no action and holds still for the 35 steps left (-1.75)
    agent = _agent(_task(horizon_steps=40), max_steps=8)
    g = agent.graph
    a = g.add_node(np.array([0.3, 0.1]))
    g.add_edge(START, a, 0.2, -0.2, 0.1)
    g.add_edge(a, GOAL, 0.8, -0.8, 0.1)
    agent._dirty = True
    ep = agent.run_episode(greedy=True)
    assert ep.reward == pytest.approx(-0.2 - 35 * 0.05, abs=1e-12) and not ep.reached_goal
    assert ep.time == pytest.approx(0.2 + 35 * 0.05, abs=1e-12)
