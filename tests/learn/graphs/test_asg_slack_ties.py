"""The graph agent's round-off slacks at exact ties (thesis Sec. 3.2.2, 3.4.1), and the
training loop's default episode bound.

The agent and the reward prediction compare with a slack of ``1e-12``: the time steps of
controller and task, the search radius of ``_connect`` (``r_c + eps_s + L``), the prefilter of the
areas (``eps_s + L``) and the angle test (``cos >= cos(max_angle) - 1e-12``). Each test builds a
case exactly at (or just inside) the slack with dyadic numbers, whose sums and differences are
exact in floating point (``delta = 2^-50``, far below ``1e-12 ~ 2^-39.9``), so that a sign flip
of the slack or a strict comparison changes the result; the closed search radius of ``_connect``
needs a round-off tie in a coarse metric instead (found by a seeded search). Seed 0; exact
comparisons or 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import BoundsError
from ocskills.learn.graphs import AsgConfig, GraphAgent, PredictionConfig, StateGraph
from ocskills.learn.graphs.agent import Episode
from ocskills.learn.graphs.reward_prediction import predict_new_edge
from ocskills.tasks import make_task

DELTA = 2.0**-50


def test_time_steps_exactly_1e_12_apart_are_the_same() -> None:
    # task dt 1e-12, controller dt 2e-12 (= 2 * 1e-12 exactly): |difference| = 1e-12 is
    # round-off, so the dt check passes and the start check raises next (the start (2, 0.5)
    # lies outside the unit square). A strict check ">= 1e-12" would raise the ConfigError.
    task = make_task("puddle-static", puddles=(), dt=1e-12)
    assert 2e-12 - 1e-12 == 1e-12
    for dt_c in (2e-12, 1e-12):
        with pytest.raises(BoundsError, match=r"^start\[0\] = 2 lies outside its bounds "
                           r"\[0, 1\]$"):
            GraphAgent(task, StraightLineController(np.ones(2), dt_c), rng=0,
                       start=np.array([2.0, 0.5]))


def test_the_search_radius_of_connect_includes_a_source_just_inside_it() -> None:
    # on the line y = 0.5 (scale 1): new node n = 0.875, its neighbor m = 0.75 + delta
    # (0.125 - delta < r_c = 0.125 away). The visited path x_1 = 0.625 + 2 delta -> x_2 =
    # 0.125 + 2 delta (0.5, the longest edge L) -> x_3 = 0.5625 runs from S(m) (eps_s = 0.125)
    # into T(n) (eps_t = 0.375; max_angle = pi). Its middle node x_2 lies 0.75 - 2 delta from
    # n: inside r_c + eps_s + L = 0.75 by less than 1e-12, so the edge m -> n (3 steps,
    # 0.15 s, prior -0.15) is predicted from the path (0.1 s + 0.05 s, reward -1 - 1 = -2,
    # weight exp(-2 |log 0.15 - log 0.15|) = 1): (0.1 (-0.15) + 1 (-2)) / 1.1
    pc = PredictionConfig(start_radius=0.125, target_radius=0.375, max_angle=math.pi)
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), AsgConfig(
        prediction=pc, connect_radius=0.125, time_reward=1.0), rng=0)
    g = agent.graph
    x1, x2, x3 = (g.add_node(np.array([x, 0.5])) for x in (0.625 + 2 * DELTA,
                                                           0.125 + 2 * DELTA, 0.5625))
    for s, d, t in ((x1, x2, 0.1), (x2, x3, 0.05)):
        g.set_experienced(g.add_edge(s, d, t, -t, 0.1), -1.0, t)
    assert g.max_edge_length == 0.5
    m = g.add_node(np.array([0.75 + DELTA, 0.5]))
    n = agent._add_node(np.array([0.875, 0.5]))
    assert g.distance(g.states[n], g.states[x2]) == 0.75 - 2 * DELTA
    e = g.find_edge(m, n)
    assert e is not None and g.time[e] == pytest.approx(0.15, abs=1e-12)
    assert g.reward[e] == pytest.approx((0.1 * -0.15 - 2.0) / 1.1, abs=1e-12)



def test_the_search_radius_of_connect_is_closed_at_a_round_off_tie() -> None:
    # metric scale 2^-15 (scaled distances up to 2^15, where 1e-12 is below half an ulp):
    # r_c = eps_s = R = 2^-8, eps_t = 4 R, max_angle = pi. On a line of direction 0.558 rad
    # (the nodes rounded to floats): new node n, its neighbor m (R - 0.45 ulp from n), the
    # visited path x_1 (R - 0.15 ulp from m) -> x_2 (the longest edge, L ~ 2^14) -> x_3 (3 R
    # from n, in T(n)). Round-off puts x_2 at D(n, x_2) == fl(r_c + eps_s + L + 1e-12)
    # exactly, on the closed search radius: the edge m -> n (1 step, 0.05 s, prior -0.05) is
    # predicted from the path (0.025 s + 0.025 s, weight 1, reward -2). Found by a seeded
    # search (seed 0, trial 249) over directions and offsets
    pc = PredictionConfig(start_radius=2.0**-8, target_radius=2.0**-6, max_angle=math.pi)
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), AsgConfig(
        prediction=pc, connect_radius=2.0**-8, time_reward=1.0), rng=0,
        scale=np.full(2, 2.0**-15))
    agent.queue.items.clear()
    g = agent.graph
    x1, x2, x3 = (g.add_node(np.array(x)) for x in (
        (0.7490810421925772, 0.7509658079748354), (0.3248262181917547, 0.4863758529273485),
        (0.7490809410423449, 0.7509657448916742)))
    for s, d in ((x1, x2), (x2, x3)):
        g.set_experienced(g.add_edge(s, d, 0.025, -0.025, 0.1), -1.0, 0.025)
    m = g.add_node(np.array([0.7490811433428095, 0.7509658710579965]))
    n = agent._add_node(np.array([0.7490812444930418, 0.7509659341411576]))
    reach = 2.0**-8 + 2.0**-8 + g.max_edge_length
    tie = (g.max_edge_length == g.distance(g.states[x1], g.states[x2])
           and g.distances(g.states[n])[x2] == reach + 1e-12 == reach)
    if not tie:  # the norms' last bit depends on the platform's summation (BLAS kernels)
        pytest.skip("the round-off tie this test is built on does not occur on this platform")
    e = g.find_edge(m, n)
    assert e is not None and g.time[e] == pytest.approx(0.05, abs=1e-12)
    assert g.reward[e] == pytest.approx((0.1 * -0.05 - 2.0) / 1.1, abs=1e-12)

def _straight_graph() -> tuple[StateGraph, int]:
    """x_i = (0, 0) -> x_j = (0.5, 0) (unvisited, 0.5 s, prior -0.5, weight 0.1)."""
    g = StateGraph(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    i, j = (g.add_node(np.array([x, 0.0])) for x in (0.0, 0.5))
    return g, g.add_edge(i, j, 0.5, -0.5, 0.1)


def test_the_areas_prefilter_keeps_a_middle_node_just_inside_eps_s_plus_l() -> None:
    # e_new = (0, 0) -> (0.5, 0) (L = 0.5); visited path x_1 = 0.25 - delta (in S, eps_s =
    # 0.25) -> x_2 = 0.75 - delta (0.5 long) -> x_j (in T, eps_t = 0.125; max_angle = pi):
    # x_2 lies 0.75 - delta from x_i, inside eps_s + L = 0.75 by less than 1e-12. One update
    # from the path: 0.25 s + 0.25 s (weight 1), reward -1 - 1: (0.1 (-0.5) + 1 (-2)) / 1.1
    g, e_new = _straight_graph()
    x1, x2 = (g.add_node(np.array([x, 0.0])) for x in (0.25 - DELTA, 0.75 - DELTA))
    for s, d in ((x1, x2), (x2, int(g.dst[e_new]))):
        g.set_experienced(g.add_edge(s, d, 0.25, -0.25, 0.1), -1.0, 0.25)
    assert g.max_edge_length == 0.5
    pc = PredictionConfig(start_radius=0.25, target_radius=0.125, max_angle=math.pi)
    assert predict_new_edge(g, e_new, pc) == 1
    assert g.reward[e_new] == pytest.approx((0.1 * -0.5 - 2.0) / 1.1, abs=1e-12)


def _angle_with_slack_at(c: float) -> float:
    """An angle ``a`` with ``cos(a) - 1e-12 == c`` exactly (acos's result stepped ulp by ulp)."""
    a = math.acos(c + 1e-12)
    for k in range(64):
        for b in (a + k * math.ulp(a), a - k * math.ulp(a)):
            if math.cos(b) - 1e-12 == c:
                return b
    raise AssertionError(f"no angle with cos(a) - 1e-12 == {c}")


@pytest.mark.parametrize("above", [False, True])
def test_the_angle_test_keeps_a_cosine_exactly_at_the_slack(above: bool) -> None:
    # e_new = (0, 0) -> (0.75, 1) (|ref| = 1.25); the visited edge (-0.25, 0.5) -> (0.75, 0.5)
    # (d = (1, 0), from S into T, eps = 1) has cos = 0.75 / 1.25 = fl(0.6), computed exactly.
    # With cos(max_angle) - 1e-12 == fl(0.6) it is aligned and gives one update (weight 1 at
    # equal times, reward -2); one ulp of the angle smaller puts the bound above it: none
    g = StateGraph(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    i, j, a, b = (g.add_node(np.array(x)) for x in ((0.0, 0.0), (0.75, 1.0), (-0.25, 0.5),
                                                    (0.75, 0.5)))
    e_new = g.add_edge(i, j, 1.0, -1.0, 0.1)
    g.set_experienced(g.add_edge(a, b, 1.0, -1.0, 0.1), -2.0, 1.0)
    angle = _angle_with_slack_at(0.6)
    if above:
        angle = math.nextafter(angle, 0.0)
        assert math.cos(angle) - 1e-12 > 0.6
    pc = PredictionConfig(start_radius=1.0, target_radius=1.0, max_angle=angle)
    assert predict_new_edge(g, e_new, pc) == (0 if above else 1)
    assert g.reward[e_new] == pytest.approx(-1.0 if above else (0.1 * -1.0 - 2.0) / 1.1,
                                            abs=1e-12)


def test_train_runs_at_most_100_000_episodes_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    # stand-in episodes of 1 s each (no refinement: the phase stays "explore") and a time
    # bound never reached: train stops after exactly 100 000 episodes, the default of max_episodes
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), rng=0)
    ep = Episode(-1.0, 1.0, False, 0.0)

    def run_episode(greedy: bool = False) -> Episode:
        agent.training_time += 1.0
        return ep

    monkeypatch.setattr(agent, "run_episode", run_episode)
    monkeypatch.setattr(agent, "_update_phase", lambda: None)
    new = agent.train(math.inf)
    assert len(new) == 100_000 and agent.training_time == 100_000.0
