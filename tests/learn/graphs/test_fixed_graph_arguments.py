"""The fixed-graph learner of Sec. 3.4.2 on hand-built graphs: its arguments, the executed edge
outcomes, the optimum on them (both discount modes, by hand) and the greedy return.

Obstacle-free puddle world (dt = 0.05 s, speed 1 per axis); values by hand to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocskills.control.local import LocalPlan, StraightLineController
from ocskills.core.exceptions import ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.graphs import GOAL, START, AsgConfig
from ocskills.learn.graphs.fixed_graph import (
    FIXED_PHASE,
    EdgeOutcomes,
    FixedGraphAgent,
    edge_outcomes,
    greedy_return,
    optimal_return,
)
from ocskills.tasks import make_task


class RefusingController(StraightLineController):
    """A straight-line controller that finds no plan to one target state."""

    def __init__(self, refused: FloatArray, dt: float) -> None:
        super().__init__(np.ones(2), dt)
        self.refused = np.asarray(refused, dtype=float)

    def plan(self, start: FloatArray, target: FloatArray) -> LocalPlan | None:
        if np.array_equal(target, self.refused):
            return None
        return super().plan(start, target)


class StandingController(StraightLineController):
    """Plans of one zero control step: the execution ends where it starts."""

    def __init__(self, dt: float) -> None:
        super().__init__(np.ones(2), dt)

    def plan(self, start: FloatArray, target: FloatArray) -> LocalPlan | None:
        return LocalPlan(start.copy(), target.copy(), np.zeros((1, 2)), self.dt)


def _empty_agent(**cfg: float | str) -> FixedGraphAgent:
    task = make_task("puddle-static", puddles=())
    ctrl = StraightLineController(np.ones(2), task.dt)
    return FixedGraphAgent(task, ctrl, np.zeros((0, 2)), AsgConfig(**cfg), rng=0)  # type: ignore[arg-type]


def test_arguments_reach_the_agent() -> None:
    # seed 3: the start node's 8 candidate laws draw (8, 2) normals before the queue is cleared
    task = make_task("puddle-static", puddles=())
    cfg = AsgConfig(connect_radius=0.15)
    start, goal, scale = np.array([0.2, 0.1]), np.array([0.8, 0.7]), np.array([1.0, 2.0])
    nodes = np.array([[0.3, 0.1], [0.5, 0.5]])
    agent = FixedGraphAgent(task, StraightLineController(np.ones(2), task.dt), nodes, cfg,
                            start=start, goal=goal, scale=scale, rng=3)
    assert agent.config is cfg and agent.phase == FIXED_PHASE == "fixed"
    np.testing.assert_array_equal(agent.graph.states, [start, goal, *nodes])
    np.testing.assert_array_equal(agent.graph.scale, scale)
    assert len(agent.queue) == 0
    # connect radius 0.15 in the scaled metric: only x^S <-> (0.3, 0.1) (distance 0.1)
    assert agent.graph.n_edges == 2 and agent.graph.find_edge(START, 2) is not None
    ref = np.random.default_rng(3)
    ref.standard_normal((cfg.n_successors, 2))
    assert agent.rng.random() == ref.random()
    with pytest.raises(ShapeError, match=r"^nodes must have shape \(any, 2\), got shape \(3,\)$"):
        FixedGraphAgent(task, StraightLineController(np.ones(2), task.dt), np.zeros(3))
    assert agent.visited_fraction == 0.0
    assert _empty_agent().visited_fraction == 0.0  # no live edge at all


def test_edge_outcomes_skip_edges_without_a_plan() -> None:
    # edges S -> a (no plan: refused), S -> b, b -> G: the later edges are still executed
    task = make_task("puddle-static", puddles=())
    a, b = np.array([0.3, 0.1]), np.array([0.6, 0.6])
    agent = FixedGraphAgent(task, RefusingController(a, task.dt), np.zeros((0, 2)), rng=0)
    g = agent.graph
    ia, ib = g.add_node(a), g.add_node(b)
    e_a = g.add_edge(START, ia, 0.2, -0.2, 0.1)
    e_b = g.add_edge(START, ib, 0.5, -0.5, 0.1)
    e_g = g.add_edge(ib, GOAL, 0.3, -0.3, 0.1)
    out = edge_outcomes(agent)
    assert out.ok.dtype == bool and out.dst.dtype == np.int64
    np.testing.assert_array_equal(out.ok, [False, True, True])
    # S -> b: 10 steps of 0.05 s at cost dt each; b -> G ends in the goal disc (terminated)
    assert out.time[e_b] == pytest.approx(0.5, abs=1e-12)
    assert out.reward[e_b] == pytest.approx(-0.5, abs=1e-12)
    assert out.dst[e_b] == ib and out.dst[e_g] == GOAL
    assert (out.reward[e_a], out.time[e_a]) == (0.0, 1.0)  # untouched defaults


def test_an_execution_ending_at_the_arrival_tolerance_arrives() -> None:
    # the executions stand still: S = (0.25, 0.5) is exactly 0.25 from a = (0.5, 0.5)
    # (binary-exact) and 0.25 + 2^-10 from b; arrival means a distance <= the tolerance
    task = make_task("puddle-static", puddles=())
    cfg = AsgConfig(arrival_tolerance=0.25)
    agent = FixedGraphAgent(task, StandingController(task.dt), np.zeros((0, 2)), cfg,
                            start=np.array([0.25, 0.5]), rng=0)
    g = agent.graph
    a, b = g.add_node(np.array([0.5, 0.5])), g.add_node(np.array([0.5 + 2**-10, 0.5]))
    g.add_edge(START, a, 0.25, -0.25, 0.1)
    g.add_edge(START, b, 0.25, -0.25, 0.1)
    out = edge_outcomes(agent)
    np.testing.assert_array_equal(out.ok, [True, False])
    assert out.time[0] == pytest.approx(task.dt, abs=1e-12)


def _outcomes(dst: list[int], reward: list[float], time: list[float],
              ok: list[bool]) -> EdgeOutcomes:
    return EdgeOutcomes(np.array(dst, dtype=np.int64), np.array(reward), np.array(time),
                        np.array(ok))


def test_optimal_return_in_both_discount_modes_by_hand() -> None:
    # S -> G (r = -1, t = 2 s) or S -> a -> G (r = -0.1 and -0.2, t = 0.1 s each), r^goal = 10
    for mode in ("edge", "time"):
        agent = _empty_agent(gamma=0.5, discount_mode=mode)
        g = agent.graph
        a = g.add_node(np.array([0.5, 0.5]))
        g.add_edge(START, GOAL, 2.0, -1.0, 0.1)
        g.add_edge(START, a, 0.1, -0.1, 0.1)
        g.add_edge(a, GOAL, 0.1, -0.2, 0.1)
        out = _outcomes([GOAL, a, GOAL], [-1.0, -0.1, -0.2], [2.0, 0.1, 0.1], [True] * 3)
        if mode == "time":
            d_long, d_short = 0.5**2.0, 0.5**0.1
        else:
            d_long = d_short = 0.5
        v_a = -0.2 + d_short * 10.0
        v_s = max(-1.0 + d_long * 10.0, -0.1 + d_short * v_a)
        assert optimal_return(agent, out) == pytest.approx(v_s - 10.0, abs=1e-12)
        # an edge that did not arrive is not used: only the long edge is left
        out_fail = out._replace(ok=np.array([True, False, True]))
        assert optimal_return(agent, out_fail) == pytest.approx(-1.0 + d_long * 10 - 10, abs=1e-12)


def test_greedy_return_follows_the_policy_on_the_executed_edges() -> None:
    agent = _empty_agent()
    g = agent.graph
    a = g.add_node(np.array([0.5, 0.5]))
    e0 = g.add_edge(START, a, 0.5, -0.5, 0.1)  # edge 0 is on the greedy path
    e1 = g.add_edge(a, GOAL, 0.5, -0.5, 0.1)
    agent._dirty = True
    # executed: e0 worth -2 and arriving, e1 worth -3
    out = _outcomes([a, GOAL], [-2.0, -3.0], [1.0, 1.0], [True, True])
    assert greedy_return(agent, out) == -5.0
    # e0 did not arrive: its graph reward (-0.5) and graph target are used
    out2 = _outcomes([a, GOAL], [-2.0, -3.0], [1.0, 1.0], [False, True])
    assert greedy_return(agent, out2) == -3.5
    # outcomes of e0 only (e1 added after the execution): e1 at its graph reward
    out3 = _outcomes([a], [-2.0], [1.0], [True])
    assert greedy_return(agent, out3) == -2.5
    # an executed edge that reached the goal early ends the path there
    out4 = _outcomes([GOAL, GOAL], [-2.0, -3.0], [1.0, 1.0], [True, True])
    assert greedy_return(agent, out4) == -2.0
    g.delete_edge(e1)
    agent._dirty = True
    assert greedy_return(agent, out) == -np.inf  # no action at a: the goal is not reached
    assert e0 == 0


def test_greedy_return_of_a_policy_that_circles_is_minus_infinity() -> None:
    # gamma 0.1 and a positive cycle S <-> a (+1 each way) beats a -> G (-100): the greedy
    # policy circles without reaching the goal within n_nodes edges
    agent = _empty_agent(gamma=0.1)
    g = agent.graph
    a = g.add_node(np.array([0.5, 0.5]))
    g.add_edge(START, a, 0.5, 1.0, 0.1)
    g.add_edge(a, START, 0.5, 1.0, 0.1)
    g.add_edge(a, GOAL, 0.5, -100.0, 0.1)
    agent._dirty = True
    out = _outcomes([a, START, GOAL], [1.0, 1.0, -100.0], [0.5] * 3, [True] * 3)
    assert math.isfinite(agent.plan().values[START])
    assert greedy_return(agent, out) == -np.inf
