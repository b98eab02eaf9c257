"""The adaptive state graph of Sec. 3.2.1 at its edges: growth past the initial arrays, the
metric's boundaries, edge bookkeeping by hand, and every message in full.

Hand-built graphs; distances and means exact to round-off (tolerance 1e-12 where stated).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.learn.graphs import GOAL, START, StateGraph


def test_constructor_messages() -> None:
    with pytest.raises(ConfigError,
                       match=r"^metric scale must be positive per coordinate, got \[1\. 0\.\]$"):
        StateGraph(np.zeros(2), np.ones(2), scale=np.array([1.0, 0.0]))
    with pytest.raises(ConfigError, match=r"^metric scale must be positive per coordinate"):
        StateGraph(np.zeros(2), np.ones(2), scale=np.array([1.0, -2.0]))
    with pytest.raises(ShapeError, match=r"^goal must have shape \(2,\), got shape \(3,\)$"):
        StateGraph(np.zeros(2), np.ones(3))
    with pytest.raises(ShapeError, match=r"^start must have shape \(any,\), got shape \(2, 1\)$"):
        StateGraph(np.zeros((2, 1)), np.ones(2))
    with pytest.raises(ShapeError, match=r"^scale must have shape \(2,\), got shape \(3,\)$"):
        StateGraph(np.zeros(2), np.ones(2), scale=np.ones(3))
    with pytest.raises(ShapeError, match=r"^node state must have shape \(2,\), got shape \(3,\)$"):
        StateGraph(np.zeros(2), np.ones(2)).add_node(np.zeros(3))
    g = StateGraph(np.zeros(3), np.ones(3))
    assert (g.n_x, g.n_nodes, g.n_edges, g.n_edge_slots, g.max_edge_length) == (3, 2, 0, 0, 0.0)
    np.testing.assert_array_equal(g.scale, np.ones(3))


def test_nodes_and_edges_survive_growth_past_the_initial_arrays() -> None:
    # 16 node rows and 64 edge slots at first: 40 nodes and 150 edges need two doublings each
    g = StateGraph(np.zeros(2), np.array([1.0, 0.0]))
    rng = np.random.default_rng(0)
    xs = rng.uniform(-1, 1, (38, 2))
    for k, x in enumerate(xs):
        assert g.add_node(x) == k + 2
    pairs = [(i, (i + d) % 40) for d in (1, 2, 3, 5) for i in range(40)][:150]
    for k, (i, j) in enumerate(pairs):
        assert g.add_edge(i, j, 0.1 + k, -float(k), 0.5 + k) == k
    np.testing.assert_array_equal(g.states[2:], xs)
    np.testing.assert_array_equal(g.states[:2], [[0.0, 0.0], [1.0, 0.0]])
    n = g.n_edge_slots
    assert n == 150 and g.n_edges == 150 and g.n_nodes == 40
    np.testing.assert_array_equal(g.src[:n], [i for i, _ in pairs])
    np.testing.assert_array_equal(g.dst[:n], [j for _, j in pairs])
    np.testing.assert_allclose(g.time[:n], 0.1 + np.arange(n), atol=1e-12)
    np.testing.assert_array_equal(g.reward[:n], -np.arange(n))
    np.testing.assert_array_equal(g.weight[:n], 0.5 + np.arange(n))
    assert g.alive[:n].all() and not g.visited[:n].any() and not g.visits[:n].any()
    assert g.out_edges(0) == [0, 40, 80, 120] and g.in_edges(0) == [39, 78, 117]
    np.testing.assert_array_equal(g.out_degree(), [4] * 30 + [3] * 10)


def test_metric_boundaries_and_nearest_node() -> None:
    # D(x, y) = |(x - y) / scale| with scale (2, 1); within() is strict (< radius)
    g = StateGraph(np.zeros(2), np.array([2.0, 0.0]), scale=np.array([2.0, 1.0]))
    n = g.add_node(np.array([0.0, 0.5]))
    x = np.array([1.0, 0.0])
    np.testing.assert_allclose(g.distances(x), [0.5, 0.5, np.sqrt(0.5)], atol=1e-12)
    assert g.distance(g.states[START], g.states[GOAL]) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(g.within(x, 0.5), [])  # both at exactly 0.5
    np.testing.assert_array_equal(g.within(x, 0.5 + 1e-12), [START, GOAL])
    assert g.within(x, 1.0).dtype == np.int64
    i, d = g.nearest(np.array([0.1, 0.4]))
    assert i == n and d == pytest.approx(np.hypot(0.05, 0.1), abs=1e-12)
    e = g.add_edge(START, n, 0.5, -0.5, 0.1)
    np.testing.assert_allclose(g.edge_direction(e), [0.0, 0.5], atol=1e-12)
    f = g.add_edge(GOAL, n, 0.5, -0.5, 0.1)
    np.testing.assert_allclose(g.edge_direction(f), [-1.0, 0.5], atol=1e-12)


def test_add_edge_messages_and_boundaries() -> None:
    g = StateGraph(np.zeros(2), np.ones(2))
    for i, j in ((-1, 1), (0, 2), (2, 0), (0, -1), (1, 1)):
        with pytest.raises(ConfigError,
                           match=rf"^edge \({i}, {j}\) needs two distinct nodes of 0\.\.1$"):
            g.add_edge(i, j, 1.0, 0.0, 0.1)
    for time, reward in ((0.0, 0.0), (-1.0, 0.0), (np.inf, 0.0), (np.nan, 0.0), (1.0, np.nan),
                         (1.0, -np.inf)):
        with pytest.raises(ConfigError,
                           match=r"^edge \(0, 1\) needs time > 0 and a finite reward$"):
            g.add_edge(START, GOAL, time, reward, 0.1)
    assert g.n_edge_slots == 0  # refused edges leave no trace
    e = g.add_edge(GOAL, START, 1e-9, 0.0, 0.1)  # from node n - 1 to node 0; any time > 0
    assert (g.src[e], g.dst[e], g.visits[e]) == (GOAL, START, 0) and g.alive[e]


def test_longest_edge_and_deletion_bookkeeping() -> None:
    g = StateGraph(np.zeros(1), np.array([3.0]))
    a = g.add_node(np.array([1.0]))
    e1 = g.add_edge(START, a, 1.0, -1.0, 0.1)
    e2 = g.add_edge(START, GOAL, 3.0, -3.0, 0.1)
    e3 = g.add_edge(a, GOAL, 2.0, -2.0, 0.1)
    assert g.max_edge_length == 3.0  # the longest edge ever added
    assert g.find_edge(START, GOAL) == e2 and g.find_edge(GOAL, START) is None
    g.delete_edge(e2)
    assert g.max_edge_length == 3.0  # not reduced by a deletion (it bounds past neighborhoods)
    assert g.find_edge(START, GOAL) is None and g.in_edges(GOAL) == [e3]
    np.testing.assert_array_equal(g.live_edges(), [e1, e3])
    assert g.live_edges().dtype == np.int64 and g.n_edges == 2
    np.testing.assert_array_equal(g.out_degree(), [1, 0, 1])
    for bad in (e2, -1, 3, 64):  # dead, negative, one past the slots, past the arrays
        with pytest.raises(UnknownNameError,
                           match=rf"^unknown edge '{bad}'; valid edge names: 0, 2$"):
            g.delete_edge(bad)
        with pytest.raises(UnknownNameError, match=rf"^unknown edge '{bad}'"):
            g.set_experienced(bad, -1.0, 1.0)


def test_experience_mean_starts_from_the_first_traversal() -> None:
    # "mean" at the first traversal replaces the prediction (k = 1), as "last" does
    g = StateGraph(np.zeros(1), np.ones(1))
    e = g.add_edge(START, GOAL, 1.0, -7.0, 0.1)
    g.set_experienced(e, -2.0, 0.5, "mean")
    assert (g.reward[e], g.time[e], g.visits[e], bool(g.visited[e])) == (-2.0, 0.5, 1, True)
    g.set_experienced(e, -4.0, 1.5, "mean")
    assert (g.reward[e], g.time[e], g.visits[e]) == (-3.0, 1.0, 2)
    g.set_experienced(e, -1.0, 0.25)  # the default mode "last"
    assert (g.reward[e], g.time[e], g.visits[e]) == (-1.0, 0.25, 3)
    with pytest.raises(ConfigError, match=r"^mode must be one of \('last', 'mean'\), got 'Mean'$"):
        g.set_experienced(e, -9.0, 2.0, "Mean")
    assert (g.reward[e], g.time[e], g.visits[e]) == (-1.0, 0.25, 3)  # nothing stored


def test_batched_prediction_updates_by_hand() -> None:
    # r <- (w_e r + sum w_k y_k) / (w_e + sum w_k), w_e += sum w_k, per edge (1e-12);
    # edges without an update (or with zero total weight) keep reward and weight
    g = StateGraph(np.zeros(1), np.ones(1))
    a = g.add_node(np.array([0.5]))
    e0 = g.add_edge(START, a, 1.0, -1.0, 0.5)
    e1 = g.add_edge(a, GOAL, 1.0, -2.0, 0.25)
    e2 = g.add_edge(START, GOAL, 1.0, -3.0, 1.0)
    g.update_predictions(np.array([e0, e2, e0, e2]), np.array([-3.0, -5.0, 1.0, 4.0]),
                         np.array([1.0, 0.5, 0.5, 0.0]))
    assert g.reward[e0] == pytest.approx((0.5 * -1 + 1.0 * -3 + 0.5 * 1) / 2.0, abs=1e-12)
    assert g.weight[e0] == pytest.approx(2.0, abs=1e-12)
    assert g.reward[e2] == pytest.approx((1.0 * -3 + 0.5 * -5) / 1.5, abs=1e-12)
    assert g.weight[e2] == pytest.approx(1.5, abs=1e-12)
    assert (g.reward[e1], g.weight[e1]) == (-2.0, 0.25)
    g.update_predictions(np.array([e1]), np.array([9.0]), np.array([0.0]))  # zero weight
    assert (g.reward[e1], g.weight[e1]) == (-2.0, 0.25)
    g.update_predictions(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0))
    assert (g.reward[e1], g.weight[e1]) == (-2.0, 0.25)
