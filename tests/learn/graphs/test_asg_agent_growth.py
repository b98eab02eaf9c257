"""How the graph agent grows its graph (thesis Sec. 3.2.2, 3.3.1): local-controller edges to and
from the nodes near a new node, and the successor candidates of a visited node.

The static puddle world without puddles (``x' = x + dt u``, ``dt = 0.05`` s, ``|u_i| <= 1``)
with the straight-line controller: a plan over distance ``d`` (largest coordinate) takes
``ceil(d / 0.05)`` steps, its prior reward is ``-time_reward`` times its duration. The expected
candidates are rebuilt from the same draws of the constant control laws (a copy of the agent's
generator, seed 0). Exact comparisons or 1e-12.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.learn.graphs import GOAL, START, AsgConfig, GraphAgent, PredictionConfig
from ocskills.learn.graphs.exploration import Candidate, constant_control_laws
from ocskills.tasks import make_task


def _agent(max_steps: int = 1000, scale: tuple[float, float] | None = None,
           **cfg: Any) -> GraphAgent:
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt, max_steps),
                       AsgConfig(**cfg), scale=None if scale is None else np.array(scale),
                       rng=0)
    agent.queue.items.clear()
    agent._dirty = True
    return agent


def _duration(a: np.ndarray, b: np.ndarray) -> float:
    return max(1, math.ceil(float(np.max(np.abs(b - a))) / 0.05 - 1e-9)) * 0.05


# -- edges of a new node ---------------------------------------------------------------------
def test_a_new_node_is_connected_both_ways_to_the_nodes_strictly_within_the_radius() -> None:
    # connect_radius 0.25 (binary exact distances): p at 0.125 and x^G at 0.125 are within,
    # q at exactly 0.25 is not; x^G gets no out-edge (terminal)
    agent = _agent(connect_radius=0.25, time_reward=2.0)
    g = agent.graph
    p = g.add_node(np.array([0.75, 0.875]))
    q = g.add_node(np.array([0.875, 0.625]))
    n = agent._add_node(np.array([0.875, 0.875]))
    pairs = {(int(g.src[e]), int(g.dst[e])) for e in g.live_edges()}
    assert pairs == {(n, p), (p, n), (n, GOAL)}
    assert q not in {int(g.dst[e]) for e in g.live_edges()}
    for e in g.live_edges():
        t = _duration(g.states[g.src[e]], g.states[g.dst[e]])
        assert g.time[e] == pytest.approx(t, abs=1e-12)
        assert g.weight[e] == 0.1 and not g.visited[e]
    e = g.find_edge(n, p)
    assert e is not None and g.reward[e] == pytest.approx(-2.0 * 0.15, abs=1e-12)


def test_connecting_an_older_node_again_adds_only_the_missing_edges() -> None:
    agent = _agent(use_prediction=False)
    g = agent.graph
    a = agent._add_node(np.array([0.5, 0.5]))
    b = g.add_node(np.array([0.6, 0.5]))  # added without edges
    new = agent._connect(a)
    assert sorted((int(g.src[e]), int(g.dst[e])) for e in new) == [(a, b), (b, a)]
    assert agent._connect(a) == [] and agent._connect(b) == []
    c = g.add_node(np.array([0.5, 0.6]))
    g.add_edge(a, c, 0.1, -0.1, 0.1)  # one direction exists: only the other is added
    new = agent._connect(a)
    assert [(int(g.src[e]), int(g.dst[e])) for e in new] == [(c, a)]


def test_no_edge_where_the_local_controller_has_no_plan() -> None:
    agent = _agent(max_steps=2)  # at most 0.1 per coordinate
    g = agent.graph
    a = g.add_node(np.array([0.5, 0.5]))
    n = agent._add_node(np.array([0.65, 0.5]))
    assert g.n_edges == 0 and n == 3 and a == 2


def _predicted_from_a_visited_edge(use_prediction: bool) -> tuple[float, float]:
    """Rewards of the new edges n -> m and m -> n (see the test below)."""
    pc = PredictionConfig(start_radius=0.05, target_radius=0.05)
    agent = _agent(prediction=pc, use_prediction=use_prediction)
    g = agent.graph
    a, b = g.add_node(np.array([0.49, 0.5])), g.add_node(np.array([0.61, 0.5]))
    g.set_experienced(g.add_edge(a, b, 0.15, -0.15, 0.1), -1.0, 0.15)
    m = g.add_node(np.array([0.6, 0.5]))
    n = agent._add_node(np.array([0.5, 0.5]))
    e, back = g.find_edge(n, m), g.find_edge(m, n)
    assert e is not None and back is not None
    return float(g.reward[e]), float(g.reward[back])


def test_new_edges_are_predicted_from_the_visited_edges_nearby() -> None:
    # a visited edge a -> b (reward -1, time 0.15) starts within eps_s of the new node n and
    # ends within eps_t of its neighbor m: the new edge n -> m gets (w0 r_hat + w y) / (w0 + w)
    # with the time-similarity weight w = exp(-beta |log 0.15 - log 0.1|); the opposite
    # direction has no aligned visited path and keeps the prior -0.1
    w = math.exp(-2.0 * abs(math.log(0.15) - math.log(0.1)))
    forward, back = _predicted_from_a_visited_edge(True)
    assert forward == pytest.approx((0.1 * -0.1 + w * -1.0) / (0.1 + w), abs=1e-12)
    assert back == pytest.approx(-0.1, abs=1e-12)
    assert _predicted_from_a_visited_edge(False) == pytest.approx((-0.1, -0.1), abs=1e-12)


def test_a_new_edge_is_predicted_from_a_two_edge_path_reaching_far_from_the_node() -> None:
    # the 2-edge path a -> c -> b (both visited, 0.4 s each) runs from near n to near
    # m = n + (0.2, 0); its middle node c lies 0.44 from n, inside the searched radius
    # connect_radius + eps_s + L = 0.25 + 0.05 + 0.447 (L = |c - a|, the longest edge): the new
    # edge n -> m gets y = -1 - 1 with w = exp(-2 |log 0.8 - log 0.2|) = 1/16
    pc = PredictionConfig(start_radius=0.05, target_radius=0.05, max_angle=math.pi / 2)
    agent = _agent(prediction=pc, connect_radius=0.25)
    g = agent.graph
    a, c = g.add_node(np.array([0.3, 0.3])), g.add_node(np.array([0.5, 0.7]))
    b = g.add_node(np.array([0.5, 0.3]))
    for s, d, t in ((a, c, 0.4), (c, b, 0.4)):
        g.set_experienced(g.add_edge(s, d, t, -t, 0.1), -1.0, t)
    m = g.add_node(np.array([0.5, 0.31]))
    n = agent._add_node(np.array([0.3, 0.31]))
    e = g.find_edge(n, m)
    assert e is not None
    w = math.exp(-2.0 * abs(math.log(0.8) - math.log(0.2)))
    assert g.reward[e] == pytest.approx((0.1 * -0.2 + w * -2.0) / (0.1 + w), abs=1e-12)


# -- successor candidates --------------------------------------------------------------------
@pytest.mark.parametrize(("x_i", "scale", "level"), [
    ((0.5, 0.5), None, 0), ((0.06, 0.5), (1.0, 2.0), 0), ((0.94, 0.3), (2.0, 1.0), 0),
    ((0.1, 0.5), None, 1), ((0.9, 0.5), None, 1)])
def test_successor_candidates_by_hand(x_i: tuple[float, float],
                                      scale: tuple[float, float] | None, level: int) -> None:
    # 8 constant laws on the border of the control box, 4 // 2^level steps of 0.05 s each:
    # x = x_i + 0.05 u per step; kept if inside the closed unit square, at least theta from
    # every node and every earlier candidate (in the graph metric); worth -0.05 per step plus
    # the direct plan to x^G plus r^goal. At level 1 from x = 0.1 or 0.9 a law with u_x = -1
    # or +1 ends exactly on the border (0.1 - 0.05 - 0.05 = 0 and 0.9 + 0.05 + 0.05 = 1)
    agent = _agent(scale=scale)
    agent.level = level
    steps, theta = 4 // 2**level, 0.08 / 2**level
    g = agent.graph
    i = g.add_node(np.array(x_i))
    rng = copy.deepcopy(agent.rng)
    laws = constant_control_laws(rng, -np.ones(2), np.ones(2), 8)
    sc = np.ones(2) if scale is None else np.array(scale)
    kept: list[np.ndarray] = []
    on_border = False
    for u in laws:
        x = g.states[i].copy()
        for _ in range(steps):
            x = x + 0.05 * u
        on_border |= bool(np.any((x == 0.0) | (x == 1.0)))
        d_nodes = np.min(np.linalg.norm((g.states - x) / sc, axis=1))
        d_queue = min((float(np.linalg.norm((k - x) / sc)) for k in kept), default=np.inf)
        if np.all((x >= 0) & (x <= 1)) and d_nodes >= theta and d_queue >= theta:
            kept.append(x)
    agent._candidates_of(i)
    assert len(agent.queue) == len(kept) and 0 < len(kept) <= 8
    for c, x in zip(agent.queue.items, kept, strict=True):
        np.testing.assert_allclose(c.state, x, atol=1e-12)
        assert c.parent == i and c.controls.shape == (steps, 2)
        assert c.edge_reward == pytest.approx(-0.05 * steps, abs=1e-12)
        goal = np.array([0.9, 0.9])
        assert c.to_goal == pytest.approx(10.0 - _duration(x, goal), abs=1e-12)
    if x_i[0] in (0.06, 0.94):
        assert len(kept) < 8  # laws towards the near border leave the square
    if level == 1:  # one kept candidate lies exactly on the border
        assert on_border and any(bool(np.any((k == 0.0) | (k == 1.0))) for k in kept)


def test_candidates_at_a_finer_resolution_and_without_a_direct_plan() -> None:
    # level 3: successor_steps 4 // 8 = 0 -> 1 step; theta_min / 8. The controller reaches
    # at most 3 steps: no direct plan to x^G, the candidates are worth -inf
    agent = _agent(max_steps=3)
    agent.level = 3
    assert agent._steps() == 1 and agent.theta == 0.01
    agent._candidates_of(START)
    assert 0 < len(agent.queue) <= 8  # seed 0: one is within theta of another
    for c in agent.queue.items:
        assert c.controls.shape == (1, 2) and c.to_goal == -np.inf
        assert c.edge_reward == pytest.approx(-0.05, abs=1e-12)
    assert agent.plan().action[START] == -1  # no candidate with a finite score


def test_visited_nodes_get_candidates_once_and_only_while_exploring() -> None:
    agent = _agent()
    assert agent.visited_nodes == {START}  # its candidates were cleared by _agent
    n = agent.graph.add_node(np.array([0.5, 0.5]))
    agent._visit(GOAL)
    assert len(agent.queue) == 0
    agent._visit(n)
    k = len(agent.queue)
    assert k > 0 and agent.visited_nodes == {START, n}
    agent._visit(n)
    assert len(agent.queue) == k
    m = agent.graph.add_node(np.array([0.3, 0.7]))
    agent.phase = "refine"
    agent._visit(m)
    assert len(agent.queue) == k and m not in agent.visited_nodes


def test_the_start_gets_its_candidates_at_construction() -> None:
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), rng=0)
    assert agent.visited_nodes == {START} and len(agent.queue) > 0
    assert all(c.parent == START for c in agent.queue.items)


@pytest.mark.parametrize("blocker", ["queued at x_0", "queued at theta", "node at theta"])
def test_candidate_rejection_by_earlier_candidates_and_nodes(blocker: str) -> None:
    # node i = (0.5, 0.5); x_0 = x_i + 0.2 u_0 is the first law's state. A candidate already
    # queued at x_0 rejects it and the later laws are still tried; a queued candidate or a node
    # at exactly theta from x_0 (theta_min set to that distance, computed as the agent does)
    # does not reject it: the rejection radius is open, D < theta
    probe = _agent()
    laws = constant_control_laws(copy.deepcopy(probe.rng), -np.ones(2), np.ones(2), 8)
    x_i = np.array([0.5, 0.5])
    x0 = x_i + 0.05 * laws[0] + 0.05 * laws[0] + 0.05 * laws[0] + 0.05 * laws[0]
    other = x0 + np.array([0.0, 0.08]) * np.sign(0.5 - x0[1])
    theta = float(np.linalg.norm(other - x0)) if blocker != "queued at x_0" else 0.08
    agent = _agent(theta_min=theta)
    g = agent.graph
    i = g.add_node(x_i)
    if blocker == "node at theta":
        g.add_node(other)
    else:
        at = x0 if blocker == "queued at x_0" else other
        agent.queue.items.append(Candidate(at, START, np.zeros((1, 2)), 0.0, 0.0))
    agent._candidates_of(i)
    states = [c.state for c in agent.queue.items if c.parent == i]
    first_kept = bool(states) and np.allclose(states[0], x0, atol=1e-12)
    assert first_kept == (blocker != "queued at x_0")
    assert len(states) >= 4  # the later laws were tried


def test_the_search_radius_of_new_edges_reaches_a_far_middle_node() -> None:
    # on the line y = 0.5: new node n = 0.6, its neighbor m = 0.45; visited path
    # x_1 = 0.3 -> x_2 = 0.1 -> x_3 = 0.46 (0.2 s, 0.36 s; the longest edge L = 0.36) runs from
    # S(m) into T(n) (eps_s = eps_t = 0.2, max_angle = pi). Its middle node lies 0.5 from n:
    # beyond r_c - eps_s + L = 0.41, within r_c + eps_s + L = 0.81 (r_c = 0.25), so the new
    # edge m -> n is predicted from it: (w0 (-0.15) + w (-2)) / (w0 + w), w of 0.56 s vs 0.15 s
    pc = PredictionConfig(start_radius=0.2, target_radius=0.2, max_angle=math.pi)
    agent = _agent(prediction=pc, connect_radius=0.25)
    g = agent.graph
    x1, x2, x3 = (g.add_node(np.array([x, 0.5])) for x in (0.3, 0.1, 0.46))
    for s, d, t in ((x1, x2, 0.2), (x2, x3, 0.36)):
        g.set_experienced(g.add_edge(s, d, t, -t, 0.1), -1.0, t)
    m = g.add_node(np.array([0.45, 0.5]))
    n = agent._add_node(np.array([0.6, 0.5]))
    e = g.find_edge(m, n)
    assert e is not None and g.time[e] == pytest.approx(0.15, abs=1e-12)
    w = math.exp(-2.0 * abs(math.log(0.56) - math.log(0.15)))
    assert g.reward[e] == pytest.approx((0.1 * -0.15 + w * -2.0) / (0.1 + w), abs=1e-12)
