"""Exploration queue (Sec. 3.3.1), state-graph bookkeeping (Sec. 3.2.1) and the environment
interface (Sec. 3.5.1) at their boundaries: ties past numpy's insertion-sort size, edge arrays
filled exactly, single and zero-weight prediction updates, the arguments each task method
gets, and the dtypes of results.

Deterministic (no random numbers); values exact or to 1e-12 where stated.
"""

from __future__ import annotations

import re
from typing import Any, cast

import numpy as np
import pytest

from ocskills.core.exceptions import UnknownNameError
from ocskills.core.types import FloatArray
from ocskills.learn.graphs import (
    START,
    Candidate,
    ExplorationQueue,
    StateGraph,
    execute_controls,
    simulate_model,
)
from ocskills.tasks import make_task
from ocskills.tasks.base import EpisodicTask


def test_best_keeps_queue_order_among_ties_of_a_long_queue() -> None:
    """40 candidates with 3 distinct scores: ties in queue order (a stable sort).

    Below 17 elements numpy's default sort is an insertion sort, and stable; 40 elements reach
    its unstable partitioning (on this machine it swaps candidates 18 and 21).
    """
    q = ExplorationQueue()
    edge = -(np.arange(40) * 7 % 3).astype(float)  # scores 0, -1, -2 in a mixed order
    q.items += [Candidate(np.zeros(1), 0, np.zeros((1, 1)), float(r), 0.0) for r in edge]
    idx, s = q.best(np.zeros(1), 25)
    expected = sorted(range(40), key=lambda i: (-edge[i], i))[:25]
    np.testing.assert_array_equal(idx, expected)
    assert idx.dtype == np.int64
    np.testing.assert_array_equal(s, edge[expected])
    parents, rho = q.exits(np.zeros(0, dtype=np.int64))  # no exits: still integer parents
    assert parents.shape == (0,) and parents.dtype == np.int64 and rho.shape == (0,)


def test_edge_check_when_the_edges_fill_the_arrays() -> None:
    """64 edges fill the initial arrays: edge 64 is unknown (not an IndexError); the message
    lists the first 20 live edges, sorted as names."""
    g = StateGraph(np.zeros(1), np.ones(1))
    for k in range(63):
        g.add_node(np.array([2.0 + k]))
    for k in range(64):
        g.add_edge(START, k + 1, 1.0, -1.0, 0.1)
    assert g.n_edge_slots == 64  # the initial arrays hold 64 slots (not asserted: storage)
    names = ", ".join(sorted(str(k) for k in range(20)))
    message = f"unknown edge '64'; valid edge names: {names}"
    with pytest.raises(UnknownNameError, match=f"^{re.escape(message)}$"):
        g.delete_edge(64)


def test_a_single_update_and_an_edge_of_zero_weight_outside_the_batch() -> None:
    """One update (a batch of size 1) applies ``(w_e r + w y) / (w_e + w)``; an edge of weight 0
    that gets no update keeps its reward (no 0 / 0). Exact to 1e-12."""
    g = StateGraph(np.zeros(1), np.ones(1))
    a = g.add_node(np.array([0.5]))
    e0 = g.add_edge(START, a, 1.0, -1.0, 0.5)
    e1 = g.add_edge(a, START, 1.0, -2.0, 0.0)
    g.update_predictions(np.array([e0]), np.array([-4.0]), np.array([1.5]))
    assert g.reward[e0] == pytest.approx((0.5 * -1.0 + 1.5 * -4.0) / 2.0, abs=1e-12)
    assert g.weight[e0] == pytest.approx(2.0, abs=1e-12)
    assert (g.reward[e1], g.weight[e1]) == (-2.0, 0.0)


def test_edge_fields_keep_their_types_past_growth() -> None:
    """150 edges (past the 64 initial slots, grown twice): the edge arrays stay int64/bool, so
    they index and mask; ``edge_direction`` of a late edge is ``(x_j - x_i) / scale`` (1e-12)."""
    g = StateGraph(np.zeros(2), np.ones(2), scale=np.array([1.0, 2.0]))
    for k in range(40):
        g.add_node(np.array([0.1 * k, 0.2 * k]))
    for k in range(150):
        g.add_edge(k % 42, (k + 1 + k // 42) % 42, 1.0, -1.0, 0.1)
    for name in ("src", "dst", "visits"):
        assert getattr(g, name).dtype == np.int64, name
    assert g.visited.dtype == bool and g.alive.dtype == bool
    g.set_experienced(149, -2.0, 1.0)
    live = g.live_edges()
    np.testing.assert_array_equal(live[g.visited[live]], [149])
    i, j = int(g.src[149]), int(g.dst[149])
    np.testing.assert_allclose(g.edge_direction(149), (g.states[j] - g.states[i]) / [1.0, 2.0],
                               atol=1e-12)


class _SpyTask:
    """A 1-D task that records its arguments; its transition returns Python ints."""

    name, dt, control_bounds = "spy", 0.5, (np.array([-1.0]), np.array([1.0]))

    def __init__(self) -> None:
        self.calls: list[tuple[str, Any]] = []

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> list[int]:
        self.calls.append(("transition", (x.tolist(), u.tolist(), t)))
        return [int(x[0]) + 1]

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        self.calls.append(("step", (x.tolist(), u.tolist(), t)))
        return 1.0

    def event_cost(self, x: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        self.calls.append(("event", (x.tolist(), u.tolist(), x_next.tolist(), t)))
        return 0.5

    def terminated(self, x: FloatArray) -> bool:
        return False


def test_execute_controls_passes_each_method_its_arguments_and_returns_floats() -> None:
    """Each step calls ``transition(x, u, k)``, ``step_cost(x, u, k)`` and
    ``event_cost(x, u, x_next, k)`` with the clipped ``u``; states are float64 even when the
    start or the environment gives integers. Rewards exact."""
    spy = _SpyTask()
    trav = execute_controls(cast(EpisodicTask, spy), np.array([0]), np.array([[3.0], [-0.5]]))
    assert spy.calls == [
        ("transition", ([0.0], [1.0], 0)), ("step", ([0.0], [1.0], 0)),
        ("event", ([0.0], [1.0], [1.0], 0)),
        ("transition", ([1.0], [-0.5], 1)), ("step", ([1.0], [-0.5], 1)),
        ("event", ([1.0], [-0.5], [2.0], 1)),
    ]
    assert trav.final_state.dtype == np.float64 and trav.final_state.tolist() == [2.0]
    assert (trav.reward, trav.time, trav.terminated) == (-3.0, 1.0, False)
    empty = execute_controls(cast(EpisodicTask, spy), np.array([3]), np.zeros((0, 1)))
    assert empty.final_state.dtype == np.float64 and empty.final_state.tolist() == [3.0]
    assert (empty.reward, empty.time, empty.terminated) == (0.0, 0.0, False)


def test_simulate_model_without_controls_returns_the_start_as_floats() -> None:
    """No controls: the start state itself, as float64 (an integer start included)."""
    task = make_task("puddle-static", puddles=())
    x = simulate_model(task, np.array([0, 1]), np.zeros((0, 2)))
    assert x.dtype == np.float64 and x.tolist() == [0.0, 1.0]
