"""The graph learner on small puddle worlds: finds the goal, deletes blocked edges, bad input."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, SolverError
from ocskills.core.types import FloatArray
from ocskills.learn.graphs import GOAL, START, AsgConfig, GraphAgent
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld
from ocskills.tasks.puddles import Puddle


@dataclass(eq=False)
class WallWorld(StaticPuddleWorld):
    """Static world with a wall at x = 0.5 below ``gap_from`` (a motion across it is blocked)."""

    gap_from: float = 0.75
    wall_x: float = 0.5

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        nxt = super().transition(x, u, t)
        crosses = (x[0] < self.wall_x) != (nxt[0] < self.wall_x)
        return x.copy() if crosses and min(x[1], nxt[1]) < self.gap_from else nxt


def _crosses_wall(a: FloatArray, b: FloatArray, gap_from: float) -> bool:
    if (a[0] < 0.5) == (b[0] < 0.5):
        return False
    s = (0.5 - a[0]) / (b[0] - a[0])
    return bool(a[1] + s * (b[1] - a[1]) < gap_from)


def _agent(task: StaticPuddleWorld, **cfg: Any) -> GraphAgent:
    return GraphAgent(task, StraightLineController(np.ones(2), task.dt), AsgConfig(**cfg), rng=0)


def test_finds_the_goal_on_an_obstacle_free_world() -> None:
    task = make_task("puddle-static", puddles=())
    agent = _agent(task)
    agent.train(20.0)  # 20 s of interaction
    ret, reached = agent.evaluate()
    assert reached
    # optimal: the diagonal at full speed on both axes until the goal disc, 0.8 - 0.06/sqrt 2
    # per axis = 0.758 s -> 16 steps of 0.05 s; the learned path is within 50 % of it
    assert -1.5 * 0.8 <= ret <= -0.75
    assert np.isfinite(agent.best_path_value)


def test_a_blocked_traversal_deletes_the_edge_and_the_gap_is_found() -> None:
    task = WallWorld(puddles=(), horizon_steps=400)
    agent = _agent(task)
    agent.train(60.0)
    g = agent.graph
    dead = ~g.alive[: g.n_edge_slots]
    assert np.any(dead)  # traversals across the wall failed and their edges were deleted
    live = g.live_edges()
    for e in live[g.visited[live]]:  # no experienced edge passes through the wall
        assert not _crosses_wall(g.states[g.src[e]], g.states[g.dst[e]], task.gap_from)
    ret, reached = agent.evaluate()
    assert reached  # through the gap above y = 0.75


def test_goal_unreachable_is_an_error_not_a_hang() -> None:
    task = WallWorld(puddles=(), gap_from=2.0)  # the wall closes the whole height
    agent = _agent(task, theta_min=0.12, resolution_levels=1, connect_radius=0.25)
    with pytest.raises(SolverError, match="goal unreachable"):  # long before 1e6 s of training
        agent.train(1e6)


def test_bad_start_and_goal() -> None:
    task = make_task("puddle-static")
    ctrl = StraightLineController(np.ones(2), task.dt)
    with pytest.raises(NonFiniteError,
                       match=r"start must be finite \(no NaN or inf\), found non-finite entries"):
        GraphAgent(task, ctrl, start=np.array([np.nan, 0.1]))
    with pytest.raises(BoundsError, match=r"goal\[0\] = 1\.5 lies outside its bounds \[0, 1\]"):
        GraphAgent(task, ctrl, goal=np.array([1.5, 0.5]))
    with pytest.raises(ConfigError, match="dt"):
        GraphAgent(task, StraightLineController(np.ones(2), 0.1))
    arm = make_task("arm3-reach")
    with pytest.raises(ConfigError, match="inside an obstacle"):
        GraphAgent(arm, StraightLineController(np.ones(3), arm.dt),
                   start=np.array([-1.2, -1.2, 0.0]), goal=np.zeros(3))
    with pytest.raises(ConfigError, match="goal="):
        GraphAgent(arm, StraightLineController(np.ones(3), arm.dt))
    with pytest.raises(ConfigError, match=r"gamma must lie in \(0, 1\], got 0\.0"):
        AsgConfig(gamma=0.0)


def test_dynamic_puddle_world_with_the_bang_bang_controller() -> None:
    from ocskills.control.local import BangBangController

    task = make_task("puddle-dynamic-2d")
    ctrl = BangBangController(np.full(2, task.max_force / task.mass), task.dt, mass=task.mass,
                              max_speed=task.max_speed, max_steps=40)
    cfg = AsgConfig(theta_min=0.15, connect_radius=0.4, successor_steps=3,
                    arrival_tolerance=0.05, refine_theta=0.08)
    agent = GraphAgent(task, ctrl, cfg, scale=np.array([1.0, 1.0, 2.0, 2.0]), rng=0)
    agent.train(30.0)
    assert agent.graph.n_x == 4 and np.isfinite(agent.best_path_value)
    _, reached = agent.evaluate()
    assert reached


def test_without_prediction_unvisited_edges_keep_the_controller_estimate() -> None:
    task = make_task("puddle-static")
    agent = _agent(task, use_prediction=False)
    agent.train(20.0)
    g = agent.graph
    live = g.live_edges()
    unvisited = live[~g.visited[live]]
    assert unvisited.size > 0
    # the local controller's estimate: -1 per second of the plan (round-off)
    np.testing.assert_allclose(g.reward[unvisited], -g.time[unvisited], atol=1e-12)
    with_pred = _agent(task)
    with_pred.train(20.0)
    h = with_pred.graph
    live = h.live_edges()
    unvisited = live[~h.visited[live]]
    assert np.any(np.abs(h.reward[unvisited] + h.time[unvisited]) > 1e-6)  # some were updated


def test_losing_the_last_path_during_refinement_returns_to_exploration() -> None:
    # seed 0; a refining agent without any path to the goal (as after failed traversals
    # deleted its last one) explores again instead of stalling at the start
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), AsgConfig(), rng=0)
    agent.phase = "refine"
    assert not np.isfinite(agent.best_path_value)
    agent.train(5.0)
    assert agent.training_time >= 5.0
    assert agent.graph.n_nodes > 2


def test_refinement_starts_only_after_the_goal_was_actually_reached() -> None:
    # a path of predicted edges x^S -> n -> x^G through a closed wall before the goal is no
    # solution: the agent refines only once it has actually been in the goal (Sec. 3.2.2)
    task = WallWorld(puddles=(), gap_from=2.0, wall_x=0.8)
    agent = _agent(task)
    g = agent.graph
    n = g.add_node(np.array([0.75, 0.9]))
    g.add_edge(START, n, 0.8, -0.8, 0.1)
    g.add_edge(n, GOAL, 0.1, -0.1, 0.1)
    agent.queue.items.clear()  # no candidate scores above that path
    agent._dirty = True
    agent._update_phase()
    assert np.isfinite(agent.best_path_value) and not agent.goal_reached
    assert agent.phase == "explore" and agent.exploration_end is None
    assert agent.level == 1  # the queue ran dry without a solution: a finer resolution
    agent.goal_reached = True
    agent._update_phase()
    assert agent.phase == "refine" and agent.exploration_end == agent.training_time


def test_reaching_the_goal_is_recorded() -> None:
    task = make_task("puddle-static", puddles=())
    agent = _agent(task)
    assert not agent.goal_reached
    while not agent.episodes or not agent.episodes[-1].reached_goal:
        assert not agent.goal_reached
        agent.run_episode()
        assert len(agent.episodes) < 50  # seed 0 reaches the goal of the empty world early
    assert agent.goal_reached


def test_the_node_where_a_blocked_traversal_stopped_gets_successor_candidates() -> None:
    # "for every state x_i that the agent visits we create a set of potential successor
    # states" (Sec. 3.3.1), also where a traversal of a predicted edge was blocked: the
    # wall at x = 0.5 is closed, the edge x^S -> n runs through it
    task = WallWorld(puddles=(), gap_from=2.0)
    agent = _agent(task)
    g = agent.graph
    n = g.add_node(np.array([0.7, 0.1]))
    e = g.add_edge(START, n, 0.6, -0.6, 0.1)
    g.add_edge(n, GOAL, 0.8, -0.8, 0.1)
    agent.queue.items.clear()  # the predicted path is the only action
    agent._dirty = True
    agent.run_episode()
    assert not g.alive[e]  # the traversal failed and the edge was deleted
    k = g.n_nodes - 1
    assert k > n and g.states[k][0] < 0.5  # where it stopped, before the wall
    assert k in agent.visited_nodes  # its successor candidates were made


def test_greedy_evaluation_on_experienced_edges_ignores_optimistic_predictions() -> None:
    # a puddle on the diagonal; the unvisited direct edge x^S -> x^G keeps the controller's
    # time estimate (-0.8), the visited detour along the bottom and right border costs -1.6:
    # the greedy policy on all edges takes the puddle, the one on experienced edges the detour
    task = make_task("puddle-static", puddles=(Puddle((0.5, 0.3), (0.5, 0.7), 0.1),))
    agent = _agent(task)
    g = agent.graph
    n = g.add_node(np.array([0.9, 0.1]))
    direct = g.add_edge(START, GOAL, 0.8, -0.8, 0.1)
    for a, b in ((START, n), (n, GOAL)):
        g.set_experienced(g.add_edge(a, b, 0.8, -0.8, 0.1), -0.8, 0.8)
    agent.queue.items.clear()
    agent._dirty = True
    assert agent.greedy_path() == [START, GOAL]
    ret_all, reached_all = agent.evaluate()
    agent.config = dataclasses.replace(agent.config, greedy_edges="experienced")
    assert agent.greedy_path() == [START, n, GOAL]
    ret_exp, reached_exp = agent.evaluate()
    assert reached_all and reached_exp
    # the detour is puddle-free: about its 1.6 s minus the goal disc (tolerance 0.1 s)
    assert ret_exp == pytest.approx(-1.6 + task.goal_radius, abs=0.1)
    assert ret_all < ret_exp - 1.0  # the diagonal crosses 0.2 of puddle depth at 1 m/s
    assert g.alive[direct] and not g.visited[direct]  # evaluation leaves the learner unchanged
    with pytest.raises(ConfigError, match="greedy_edges must be one of"):
        AsgConfig(greedy_edges="visited")


def test_a_candidate_inside_the_goal_region_is_worth_the_goal_reward() -> None:
    # Sec. 3.2.1: r^goal is given on reaching the goal; a candidate whose simulated state ends
    # inside the goal region needs no direct path after it, its exploration edge is worth
    # r_hat(x_i -> x~) + r^goal (exact: the time prior of 4 steps of 0.05 s)
    task = make_task("puddle-static", puddles=(), goal_radius=0.3)
    agent = _agent(task, theta_min=1e-3, n_successors=16)
    g = agent.graph
    n = g.add_node(np.asarray(task.goal) - 0.25)  # 0.35 from the goal center, outside the disc
    agent.queue.items.clear()
    agent._candidates_of(n)
    inside = [c for c in agent.queue.items if task.terminated(c.state)]
    outside = [c for c in agent.queue.items if not task.terminated(c.state)]
    assert inside and outside  # seed 0: 16 directions, 0.2-0.28 m from 0.35 m
    for c in inside:
        assert c.to_goal == agent.config.goal_reward
        assert c.edge_reward == pytest.approx(-0.2, abs=1e-12)
    for c in outside:  # the direct local controller to x^G is charged after them
        assert c.to_goal < agent.config.goal_reward


def test_experience_update_is_checked() -> None:
    with pytest.raises(ConfigError, match="experience_update must be one of"):
        AsgConfig(experience_update="first")
