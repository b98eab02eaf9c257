"""Reward prediction (Sec. 3.4, Fig. 3.2) at the edges of its cases: which connections must
*not* be updated, the ``only`` and ``edges`` restrictions, and the first experienced reward.

Hand-built graphs: ``e_cur`` from ``x_i = (0, 0)`` to ``x_j = (1, 0)``, traversed with reward
-2 in 1 s; starting and target radii 0.3; exact comparisons (no arithmetic on the rewards).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.graphs import (
    START,
    PredictionConfig,
    StateGraph,
    predict_new_edge,
    propagate_experience,
    time_similarity,
)
from ocskills.learn.graphs.reward_prediction import _Updates


def _graph(traversed: bool = True) -> tuple[StateGraph, int, int, int]:
    g = StateGraph(np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    i = g.add_node(np.array([0.0, 0.0]))
    j = g.add_node(np.array([1.0, 0.0]))
    e_cur = g.add_edge(i, j, 1.0, -1.0, 0.1)
    if traversed:
        g.set_experienced(e_cur, -2.0, 1.0)
    return g, i, j, e_cur


def _cfg(*cases: str) -> PredictionConfig:
    return PredictionConfig(start_radius=0.3, target_radius=0.3, cases=cases or ("a", "b", "c",
                                                                                 "d"))


def _node(g: StateGraph, x: float, y: float) -> int:
    return g.add_node(np.array([x, y]))


def _case_a_updates(x_i: tuple[float, float], x_j: tuple[float, float],
                    a: tuple[float, float], b: tuple[float, float],
                    scale: tuple[float, float]) -> bool:
    """Whether case (a) (radii 0.3) updates the edge a -> b after e_cur = x_i -> x_j (1 s,
    reward -2) in a graph of that metric scale."""
    g = StateGraph(np.zeros(2), np.ones(2), scale=np.array(scale))
    e_cur = g.add_edge(_node(g, *x_i), _node(g, *x_j), 1.0, -1.0, 0.1)
    g.set_experienced(e_cur, -2.0, 1.0)
    e = g.add_edge(_node(g, *a), _node(g, *b), 1.0, -1.0, 0.1)
    return propagate_experience(g, e_cur, _cfg("a")) == 1 and bool(g.reward[e] != -1.0)


def test_two_edge_paths_of_unvisited_edges_are_not_updated() -> None:
    # cases (b) and (c) need exactly one visited edge on the path; both unvisited: no update
    g, _, _, e_cur = _graph()
    x1, x2, x3 = _node(g, 0.05, -0.1), _node(g, 0.5, -0.1), _node(g, 1.0, -0.1)
    e1 = g.add_edge(x1, x2, 0.45, -0.45, 0.1)
    e2 = g.add_edge(x2, x3, 0.5, -0.5, 0.1)
    assert propagate_experience(g, e_cur, _cfg("b", "c")) == 0
    assert (g.reward[e1], g.reward[e2], g.weight[e1], g.weight[e2]) == (-0.45, -0.5, 0.1, 0.1)


def test_case_d_needs_a_visited_edge_into_x_i() -> None:
    # a visited edge q -> r that does not end in x_i is no predecessor: q -> T is not updated
    g, _, _, e_cur = _graph()
    q, r, t = _node(g, -0.5, 0.1), _node(g, -0.1, 0.1), _node(g, 1.0, 0.1)
    g.set_experienced(g.add_edge(q, r, 0.4, -0.4, 0.1), -0.4, 0.4)
    e = g.add_edge(q, t, 1.5, -1.5, 0.1)
    assert propagate_experience(g, e_cur, _cfg("d")) == 0
    assert g.reward[e] == -1.5


def test_only_restricts_the_updated_edges() -> None:
    g, _, _, e_cur = _graph()
    a1 = g.add_edge(_node(g, 0.1, 0.1), _node(g, 1.05, 0.05), 0.9, -0.9, 0.1)
    a2 = g.add_edge(_node(g, 0.1, -0.1), _node(g, 1.05, -0.05), 0.9, -0.9, 0.1)
    assert propagate_experience(g, e_cur, _cfg("a"), only=[a1]) == 1
    assert g.reward[a1] != -0.9 and g.reward[a2] == -0.9
    assert propagate_experience(g, e_cur, _cfg("a"), only=[]) == 0
    assert propagate_experience(g, e_cur, _cfg("a")) == 2


def test_new_edge_prediction_uses_only_fully_visited_paths_and_the_given_edges() -> None:
    # x_i -> mid visited, mid -> x_j unvisited: no known 2-edge path for a -> x_j
    g, i, j, _ = _graph(traversed=False)
    g.delete_edge(0)  # no direct edge x_i -> x_j
    mid = _node(g, 0.5, 0.2)
    g.set_experienced(g.add_edge(i, mid, 0.5, -1.0, 0.1), -1.0, 0.5)
    g.add_edge(mid, j, 0.5, -1.5, 0.1)
    e_new = g.add_edge(_node(g, 0.1, 0.0), j, 0.9, -0.9, 0.1)
    assert predict_new_edge(g, e_new, _cfg()) == 0 and g.reward[e_new] == -0.9
    # with a visited direct edge x_i -> x_j: searched among all edges, not among `edges`
    h, _, j, e_cur = _graph()
    e_new = h.add_edge(_node(h, 0.1, 0.0), j, 0.9, -0.9, 0.1)
    assert predict_new_edge(h, e_new, _cfg(), edges=np.array([e_new])) == 0
    assert h.reward[e_new] == -0.9
    assert predict_new_edge(h, e_new, _cfg(), edges=np.array([e_cur, e_new])) == 1
    # a visited edge is not predicted
    assert predict_new_edge(h, e_cur, _cfg()) == 0 and h.reward[e_cur] == -2.0


def test_the_first_experience_replaces_even_an_extreme_prediction() -> None:
    # "mean" at the first traversal is the experienced value itself, not r + (r_1 - r) / 1
    # (which loses it to round-off next to a prediction of -1e20)
    g = StateGraph(np.zeros(1), np.ones(1))
    e = g.add_edge(START, 1, 1e20, -1e20, 0.1)
    g.set_experienced(e, -1.0, 0.5, "mean")
    assert (g.reward[e], g.time[e]) == (-1.0, 0.5)


def test_starting_and_target_areas_are_open_balls() -> None:
    # S = {x : D(x, x_i) < eps_s}, T = {x : D(x, x_j) < eps_t} with eps = 0.25: an edge from a
    # node exactly 0.25 from x_i (or into one exactly 0.25 from x_j; binary-exact distances) is
    # not in the connection; 0.25 - 2^-10 is
    cfg = PredictionConfig(start_radius=0.25, target_radius=0.25, cases=("a",))
    for a, b, n in (((0.25, 0.0), (1.05, 0.0), 0), ((0.1, 0.0), (1.25, 0.0), 0),
                    ((0.25 - 2**-10, 0.0), (1.25 - 2**-10, 0.0), 1)):
        g, _, _, e_cur = _graph()
        e = g.add_edge(_node(g, *a), _node(g, *b), 0.9, -0.9, 0.1)
        assert propagate_experience(g, e_cur, cfg) == n
        assert (g.reward[e] == -0.9) == (n == 0)


def test_the_angle_test_uses_the_scaled_metric() -> None:
    # scale (1, 4), e_cur from x_i = (2, 1) to x_j = (1, 1.8): scaled direction (-1, 0.2); the
    # edge (2.05, 1.2) -> (1, 1) runs at (-1.05, -0.05) scaled, 14 degrees off (aligned), but
    # 48 degrees off unscaled; its ends lie in S and T of radius 0.3 in the scaled metric
    assert _case_a_updates((2.0, 1.0), (1.0, 1.8), (2.05, 1.2), (1.0, 1.0), (1.0, 4.0))


def test_prediction_config_boundaries_and_messages() -> None:
    # radii > 0, beta >= 0, w0 > 0, max_angle in (0, pi]; cases a subset of "abcd"
    PredictionConfig(start_radius=1e-12, target_radius=1e-12, beta=0.0, initial_weight=1e-12,
                     max_angle=math.pi, cases=())
    PredictionConfig(max_angle=1e-12)
    radii = r"^reward prediction radii eps_s, eps_t must be positive$"
    for kw in ({"start_radius": 0.0}, {"target_radius": 0.0}, {"start_radius": -1.0}):
        with pytest.raises(ConfigError, match=radii):
            PredictionConfig(**kw)  # type: ignore[arg-type]
    rest = r"^need beta >= 0, initial_weight > 0 and max_angle in \(0, pi\]$"
    for kw in ({"beta": -1e-12}, {"initial_weight": 0.0}, {"max_angle": 0.0},
               {"max_angle": math.pi + 1e-12}, {"beta": math.nan}):
        with pytest.raises(ConfigError, match=rest):
            PredictionConfig(**kw)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^unknown reward-prediction cases \['e', 'x'\]; "
                       r"valid: a, b, c, d$"):
        PredictionConfig(cases=("x", "a", "e"))


def test_time_similarity_in_closed_form() -> None:
    # w = exp(-beta |log t1 - log t2|): symmetric, 1 at equal times, (t_min / t_max)^beta
    t1 = np.array([1.0, 2.0, 0.5, 4.0])
    t2 = np.array([1.0, 1.0, 2.0, 0.25])
    w = time_similarity(t1, t2, 1.5)
    np.testing.assert_allclose(w, [1.0, 0.5**1.5, 0.25**1.5, (1 / 16) ** 1.5], rtol=1e-12)
    np.testing.assert_allclose(time_similarity(t2, t1, 1.5), w, rtol=1e-12)
    np.testing.assert_array_equal(time_similarity(t1, t2, 0.0), np.ones(4))
    assert time_similarity(3.0, 0.75, 0.5) == pytest.approx(0.5, rel=1e-12)


def test_updates_of_one_batch_are_one_confidence_weighted_mean() -> None:
    # the batch of updates on its own: a scalar value broadcast to its edges, visited edges
    # dropped, `only` applied, one confidence-weighted mean per edge (w_e = 0.5 at first)
    g = StateGraph(np.zeros(1), np.ones(1))
    e = g.add_edge(START, 1, 1.0, -1.0, 0.5)
    v = g.add_edge(1, START, 1.0, -1.0, 0.5)
    g.set_experienced(v, -3.0, 1.0)
    ups = _Updates()
    ups.add(np.array([e, v]), np.array(-2.0), np.array([0.25, 1.0]))
    ups.add(np.array([e]), np.array([-4.0]), np.array([0.25]))
    assert ups.apply(g, None) == 2  # two updates of e; v is visited
    assert g.reward[e] == pytest.approx((0.5 * -1 + 0.25 * -2 + 0.25 * -4) / 1.0, abs=1e-12)
    assert g.weight[e] == 1.0 and g.reward[v] == -3.0
    assert _Updates().apply(g, None) == 0
    ups = _Updates()
    ups.add(np.array([e]), np.array(0.0), np.array([1.0]))
    assert ups.apply(g, [v]) == 0 and g.reward[e] == -2.0
    assert ups.apply(g, iter([e])) == 1 and g.reward[e] == pytest.approx(-1.0, abs=1e-12)


def test_the_angle_test_is_independent_of_the_length_of_e_cur() -> None:
    # e_cur of length 0.5, (0, 0) -> (0.5, 0); the edge (0.1, 0.05) -> (0.55, 0.25) runs 24
    # degrees off (cos 0.91 >= cos 45 degrees): case (a) updates it. The cosine is
    # d . ref / (|d| |ref|); dividing by |ref| instead, or bounding |ref| below by 1, gives
    # 0.23 or 0.46 and would drop it
    assert _case_a_updates((0.0, 0.0), (0.5, 0.0), (0.1, 0.05), (0.55, 0.25), (1.0, 1.0))


def test_an_edge_at_exactly_the_largest_angle_is_aligned() -> None:
    # max_angle = pi / 2: the first edge of the path x_1 = (0, 0.1) -> x_2 = (0, 0.5) is
    # perpendicular to e_cur (cos = 0, exact), the second x_2 -> x_3 = (1, 0.1) visited:
    # case (b) updates the first (cos 0 >= cos(pi / 2) = 6e-17 up to the 1e-12 slack)
    g, _, _, e_cur = _graph()
    x1, x2, x3 = _node(g, 0.0, 0.1), _node(g, 0.0, 0.5), _node(g, 1.0, 0.1)
    e1 = g.add_edge(x1, x2, 0.4, -0.4, 0.1)
    g.set_experienced(g.add_edge(x2, x3, 1.0, -1.0, 0.1), -1.0, 1.0)
    cfg = PredictionConfig(start_radius=0.3, target_radius=0.3, max_angle=math.pi / 2,
                           cases=("b",))
    assert propagate_experience(g, e_cur, cfg) == 1 and g.reward[e1] != -0.4


def test_only_does_not_let_visited_edges_be_updated() -> None:
    g = StateGraph(np.zeros(1), np.ones(1))
    e = g.add_edge(START, 1, 1.0, -1.0, 0.5)
    v = g.add_edge(1, START, 1.0, -1.0, 0.5)
    g.set_experienced(v, -3.0, 1.0)
    ups = _Updates()
    ups.add(np.array([e, v]), np.array(-2.0), np.array([0.5, 0.5]))
    assert ups.apply(g, [e, v]) == 1
    assert g.reward[v] == -3.0 and g.reward[e] == pytest.approx(-1.5, abs=1e-12)
