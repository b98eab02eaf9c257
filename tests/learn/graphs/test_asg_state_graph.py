"""The array-stored adaptive state graph."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError, UnknownNameError
from ocskills.learn.graphs import GOAL, START, StateGraph


def test_starts_with_start_and_goal_and_deletes_edges() -> None:
    g = StateGraph(np.zeros(2), np.ones(2))
    assert g.n_nodes == 2 and g.n_edges == 0
    np.testing.assert_array_equal(g.states[START], [0, 0])
    np.testing.assert_array_equal(g.states[GOAL], [1, 1])
    n = g.add_node(np.array([0.5, 0.5]))
    e1 = g.add_edge(START, n, 0.5, -0.5, 0.1)
    e2 = g.add_edge(n, GOAL, 0.5, -0.5, 0.1)
    assert g.out_edges(START) == [e1] and g.in_edges(GOAL) == [e2]
    g.delete_edge(e1)
    assert g.n_edges == 1 and g.out_edges(START) == [] and g.find_edge(START, n) is None
    np.testing.assert_array_equal(g.live_edges(), [e2])
    with pytest.raises(UnknownNameError, match=r"unknown edge"):
        g.delete_edge(e1)
    with pytest.raises(ConfigError, match=r"edge \(2, 2\) needs two distinct nodes of 0\.\.2"):
        g.add_edge(n, n, 1.0, 0.0, 0.1)
    with pytest.raises(NonFiniteError,
                       match=r"node state must be finite \(no NaN or inf\), found non-finite"):
        g.add_node(np.array([np.nan, 0.0]))


def test_prediction_updates_are_confidence_weighted_means() -> None:
    g = StateGraph(np.zeros(1), np.ones(1))
    e = g.add_edge(START, GOAL, 1.0, -1.0, 0.5)
    g.update_prediction(e, -3.0, 1.5)
    assert g.reward[e] == pytest.approx((0.5 * -1 + 1.5 * -3) / 2.0, abs=1e-15)
    assert g.weight[e] == pytest.approx(2.0, abs=1e-15)
    # batched updates give the same mean as sequential ones (round-off)
    h = StateGraph(np.zeros(1), np.ones(1))
    f = h.add_edge(START, GOAL, 1.0, -1.0, 0.5)
    h.update_predictions(np.array([f, f]), np.array([-3.0, 2.0]), np.array([1.5, 0.25]))
    g.update_prediction(e, 2.0, 0.25)
    assert h.reward[f] == pytest.approx(g.reward[e], abs=1e-14)
    assert h.weight[f] == pytest.approx(g.weight[e], abs=1e-14)


def test_metric_scale() -> None:
    g = StateGraph(np.zeros(2), np.array([1.0, 2.0]), scale=np.array([1.0, 2.0]))
    assert g.distance(g.states[0], g.states[1]) == pytest.approx(np.sqrt(2.0), abs=1e-15)
    np.testing.assert_array_equal(g.within(np.array([0.9, 2.0]), 0.2), [GOAL])


def test_further_traversals_replace_or_average_the_experience() -> None:
    # the first traversal replaces the prediction; later ones replace it again ("last") or
    # enter the running mean ("mean"): (-1 - 3 - 2.5) / 3 and (0.5 + 0.7 + 0.65) / 3 s
    # (exact arithmetic, tolerance 1e-12)
    for mode, reward, time in (("last", -2.5, 0.65), ("mean", -13 / 6, 0.6 + 0.05 / 3)):
        g = StateGraph(np.zeros(2), np.ones(2))
        e = g.add_edge(START, GOAL, 0.4, -0.4, 0.1)
        g.set_experienced(e, -1.0, 0.5, mode)
        assert (g.reward[e], g.time[e], g.visits[e]) == (-1.0, 0.5, 1)
        g.set_experienced(e, -3.0, 0.7, mode)
        g.set_experienced(e, -2.5, 0.65, mode)
        assert g.visits[e] == 3 and g.visited[e]
        assert g.reward[e] == pytest.approx(reward, abs=1e-12)
        assert g.time[e] == pytest.approx(time, abs=1e-12)
    g.set_experienced(e, -5.0, 0.6, "mean")  # a fourth: (-6.5 - 5) / 4
    assert g.reward[e] == pytest.approx(-11.5 / 4, abs=1e-12)
