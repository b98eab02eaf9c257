"""The four reward-prediction cases of Fig. 3.2 on hand-built graphs (thesis Sec. 3.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import ConfigError
from ocskills.learn.graphs import (
    GOAL,
    START,
    AsgConfig,
    GraphAgent,
    PredictionConfig,
    StateGraph,
    predict_new_edge,
    propagate_experience,
    time_similarity,
)
from ocskills.learn.graphs.reward_prediction import confidence_probabilities
from ocskills.tasks import make_task

W0 = 0.1
R_CUR, T_CUR = -2.0, 1.0
BETA = 2.0


def _graph() -> tuple[StateGraph, int, int, int]:
    """e_cur from x_i = (0, 0) to x_j = (1, 0), traversed with reward -2 in 1 s."""
    g = StateGraph(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    i = g.add_node(np.array([0.0, 0.0]))
    j = g.add_node(np.array([1.0, 0.0]))
    e_cur = g.add_edge(i, j, T_CUR, -1.0, W0)
    g.set_experienced(e_cur, R_CUR, T_CUR)
    return g, i, j, e_cur


def _cfg(*cases: str, **kw: float) -> PredictionConfig:
    return PredictionConfig(start_radius=0.3, target_radius=0.3, beta=BETA, initial_weight=W0,
                            cases=cases, **kw)


def _expected(prior: float, value: float, w: float) -> float:
    return (W0 * prior + w * value) / (W0 + w)


def _visited(g: StateGraph, a: int, b: int, t: float, r: float) -> int:
    e = g.add_edge(a, b, t, -t, W0)
    g.set_experienced(e, r, t)
    return e


def test_time_similarity() -> None:
    assert time_similarity(1.0, 1.0, 3.0) == 1.0
    # relative, not absolute differences: same weight for 1 vs 2 s and 10 vs 20 s (round-off)
    assert time_similarity(1.0, 2.0, 1.5) == pytest.approx(time_similarity(10.0, 20.0, 1.5))
    assert time_similarity(1.0, 2.0, 1.0) == pytest.approx(0.5, abs=1e-15)


def test_case_a_edges_from_starting_to_target_area() -> None:
    g, _, _, e_cur = _graph()
    a = g.add_node(np.array([0.1, 0.1]))
    b = g.add_node(np.array([1.05, 0.05]))
    e = g.add_edge(a, b, 0.9, -0.9, W0)
    assert propagate_experience(g, e_cur, _cfg("b", "c", "d")) == 0
    assert g.reward[e] == -0.9
    assert propagate_experience(g, e_cur, _cfg("a")) == 1
    w = math.exp(-BETA * abs(math.log(0.9)))
    assert g.reward[e] == pytest.approx(_expected(-0.9, R_CUR, w), abs=1e-12)
    assert g.weight[e] == pytest.approx(W0 + w, abs=1e-12)


def test_case_b_unvisited_first_edge_of_a_two_edge_path() -> None:
    g, _, _, e_cur = _graph()
    x1 = g.add_node(np.array([0.05, -0.1]))
    x2 = g.add_node(np.array([0.5, -0.1]))
    x3 = g.add_node(np.array([1.0, -0.1]))
    e1 = g.add_edge(x1, x2, 0.45, -0.45, W0)
    e2 = _visited(g, x2, x3, 0.5, -3.0)
    assert propagate_experience(g, e_cur, _cfg("a", "c", "d")) == 0
    assert propagate_experience(g, e_cur, _cfg("b")) == 1
    w = math.exp(-BETA * abs(math.log(0.95)))
    assert g.reward[e1] == pytest.approx(_expected(-0.45, R_CUR * 0.45 / 0.95, w), abs=1e-12)
    assert g.reward[e2] == -3.0  # visited edges keep their experienced reward


def test_case_c_unvisited_edge_from_a_direct_successor_into_the_target_area() -> None:
    g, i, _, e_cur = _graph()
    x2 = g.add_node(np.array([0.4, 0.1]))
    x3 = g.add_node(np.array([1.1, 0.1]))
    _visited(g, i, x2, 0.4, -0.7)
    e2 = g.add_edge(x2, x3, 0.7, -0.7, W0)
    assert propagate_experience(g, e_cur, _cfg("a", "b", "d")) == 0
    assert propagate_experience(g, e_cur, _cfg("c")) == 1
    w = math.exp(-BETA * abs(math.log(1.1)))
    assert g.reward[e2] == pytest.approx(_expected(-0.7, R_CUR * 0.7 / 1.1, w), abs=1e-12)


def test_case_d_direct_edges_from_a_predecessor_into_the_target_area() -> None:
    g, i, _, e_cur = _graph()
    p = g.add_node(np.array([-0.5, 0.0]))
    _visited(g, p, i, 0.5, -4.0)  # e_p, e.g. through a puddle
    t_far = g.add_node(np.array([1.0, 0.1]))
    e = g.add_edge(p, t_far, 1.5, -1.5, W0)
    assert propagate_experience(g, e_cur, _cfg("a", "b", "c")) == 0
    assert propagate_experience(g, e_cur, _cfg("d")) == 1
    w = math.exp(-BETA * abs(math.log(1.5) - math.log(1.5)))  # path 0.5 + 1.0 s vs 1.5 s
    assert g.reward[e] == pytest.approx(_expected(-1.5, R_CUR - 4.0, w), abs=1e-12)


def test_angle_exclusion() -> None:
    g = StateGraph(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    i = g.add_node(np.array([0.0, 0.0]))
    j = g.add_node(np.array([0.2, 0.0]))
    e_cur = g.add_edge(i, j, 0.2, -0.2, W0)
    g.set_experienced(e_cur, R_CUR, 0.2)
    a = g.add_node(np.array([0.0, -0.1]))
    b = g.add_node(np.array([0.05, 0.15]))  # from S to T, but at ~79 degrees to e_cur
    e = g.add_edge(a, b, 0.25, -0.25, W0)
    assert propagate_experience(g, e_cur, _cfg("a")) == 0
    assert propagate_experience(g, e_cur, _cfg("a", max_angle=math.pi / 2)) == 1
    assert g.reward[e] != -0.25


def test_new_edge_predicted_from_known_paths() -> None:
    g, i, j, e_cur = _graph()
    mid = g.add_node(np.array([0.5, 0.2]))
    _visited(g, i, mid, 0.5, -1.0)
    _visited(g, mid, j, 0.5, -1.5)
    a = g.add_node(np.array([0.1, 0.0]))
    e = g.add_edge(a, j, 0.9, -0.9, W0)
    assert predict_new_edge(g, e, _cfg()) == 2  # the direct edge e_cur and the 2-edge path
    w1 = math.exp(-BETA * abs(math.log(1.0) - math.log(0.9)))
    expected = (W0 * -0.9 + w1 * R_CUR + w1 * -2.5) / (W0 + 2 * w1)
    assert g.reward[e] == pytest.approx(expected, abs=1e-12)


def test_bad_config() -> None:
    with pytest.raises(ConfigError, match="valid: a, b, c, d"):
        PredictionConfig(cases=("e",))
    with pytest.raises(ConfigError, match=r"reward prediction radii eps_s, eps_t must be positive"):
        PredictionConfig(start_radius=0.0)


def test_confidence_probabilities_favor_low_weights_among_unvisited_edges() -> None:
    w = np.array([0.1, 0.4, 2.0, 0.5])
    visited = np.array([False, False, True, False])
    p = confidence_probabilities(w, visited)
    # 1/w = 10, 2.5, -, 2 over their sum 14.5 (exact to 1e-12)
    np.testing.assert_allclose(p, [10 / 14.5, 2.5 / 14.5, 0.0, 2 / 14.5], atol=1e-12)
    np.testing.assert_allclose(confidence_probabilities(w, np.ones(4, bool)), 0.25, atol=1e-12)


def test_epsilon_actions_follow_the_confidence_weights() -> None:
    # seed 0, epsilon 1: 4000 random actions at x^S with out-edges of weights 0.1 and 0.3 and
    # a visited one; the frequencies match P = 0.75 / 0.25 / 0 within 0.03 (about 4 sigma)
    task = make_task("puddle-static", puddles=())
    cfg = AsgConfig(epsilon=1.0, confidence_exploration=True)
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), cfg, rng=0)
    g = agent.graph
    agent.phase = "refine"
    a, b = g.add_node(np.array([0.3, 0.1])), g.add_node(np.array([0.1, 0.3]))
    low = g.add_edge(START, a, 0.2, -0.2, 0.1)
    high = g.add_edge(START, b, 0.2, -0.2, 0.3)
    known = g.add_edge(START, GOAL, 0.8, -0.8, 0.1)
    g.set_experienced(known, -0.8, 0.8)
    picks = np.array([agent._choose(START, greedy=False) for _ in range(4000)])
    assert abs(np.mean(picks == low) - 0.75) < 0.03
    assert abs(np.mean(picks == high) - 0.25) < 0.03
    assert not np.any(picks == known)
    agent.config = AsgConfig(epsilon=1.0)  # uniform without the option
    picks = np.array([agent._choose(START, greedy=False) for _ in range(3000)])
    assert abs(np.mean(picks == known) - 1 / 3) < 0.03
