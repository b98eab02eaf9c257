r"""Online reward prediction for unvisited edges (thesis Sec. 3.4, Fig. 3.2).

When the current edge ``e_cur = (x_i, x_j)`` has been traversed with reward ``r_cur`` in time
``t_cur``, unvisited edges whose connection runs from the starting area
``S = {x : D(x, x_i) < eps_s}`` to the target area ``T = {x : D(x, x_j) < eps_t}`` get updates:

(a) a direct edge from ``S`` to ``T``: the value ``r_cur``;
(b) a 2-edge path ``e_1 = (x_1, x_2)``, ``e_2 = (x_2, x_3)`` with ``x_1`` in ``S``, ``x_3`` in
    ``T``, ``e_1`` unvisited and ``e_2`` visited: ``e_1`` gets ``r_cur t(e_1) / (t(e_1) + t(e_2))``;
(c) the same path with ``e_1`` visited and ``e_2`` unvisited: ``e_2`` gets
    ``r_cur t(e_2) / (t(e_1) + t(e_2))``;
(d) a visited predecessor edge ``e_p = (x_p, x_i)``: unvisited direct edges from ``x_p`` into ``T``
    get ``r_cur + r(e_p)``.

Connections with an edge enclosing an angle above ``max_angle`` with ``e_cur`` are excluded. An
update of value ``y`` from a path of total time ``t_1`` for an edge (or path) of time ``t_2`` has
the time-similarity weight

.. math:: w = \exp(-\beta\, |\log t_1 - \log t_2|)

and moves the prediction to the confidence-weighted mean of all updates so far,
``r_hat <- (w_e r_hat + w y) / (w_e + w)``, ``w_e <- w_e + w`` (the local controller's initial
estimate has ``w_e = w_0``). New edges (Sec. 3.4.1) are predicted from the known 1- and 2-edge
paths between their starting and target areas.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import BoolArray, FloatArray, IntArray
from ocskills.learn.graphs.state_graph import StateGraph

CASES = ("a", "b", "c", "d")


@dataclass(frozen=True)
class PredictionConfig:
    """Parameters of reward prediction (Sec. 3.4).

    Attributes
    ----------
    start_radius, target_radius : float
        ``eps_s`` and ``eps_t`` in the graph metric.
    beta : float
        Time-similarity sharpness ``beta`` (>= 0).
    max_angle : float
        Largest angle [rad] between an edge of a connection and ``e_cur``.
    initial_weight : float
        ``w_0`` (> 0) of the local controller's estimate.
    cases : tuple of str
        Enabled cases of Fig. 3.2 (subset of ``"abcd"``).
    """

    start_radius: float = 0.1
    target_radius: float = 0.1
    beta: float = 2.0
    max_angle: float = math.pi / 4
    initial_weight: float = 0.1
    cases: tuple[str, ...] = CASES

    def __post_init__(self) -> None:
        if not (self.start_radius > 0 and self.target_radius > 0):
            raise ConfigError("reward prediction radii eps_s, eps_t must be positive")
        if not (self.beta >= 0 and self.initial_weight > 0 and 0 < self.max_angle <= math.pi):
            raise ConfigError("need beta >= 0, initial_weight > 0 and max_angle in (0, pi]")
        bad = set(self.cases) - set(CASES)
        if bad:
            raise ConfigError(f"unknown reward-prediction cases {sorted(bad)}; valid: a, b, c, d")


def time_similarity(t1: FloatArray | float, t2: FloatArray | float, beta: float) -> FloatArray:
    """``w = exp(-beta |log t1 - log t2|)`` (elementwise)."""
    return np.asarray(np.exp(-beta * np.abs(np.log(t1) - np.log(t2))))


def confidence_probabilities(weights: FloatArray, visited: BoolArray) -> FloatArray:
    r"""Exploration probabilities of edges from their confidence weights (Sec. 3.4).

    "To preferentially improve reward estimates of low confidence, the exploration scheme may
    also take the weights into account as an additional factor for action selection": among
    the unvisited edges

    .. math:: P(e) = \frac{w_e^{-1}}{\sum_{e'\ \mathrm{unvisited}} w_{e'}^{-1}},

    visited edges (whose reward is known) get 0; if every edge is visited, all are equally
    likely.

    Parameters
    ----------
    weights : ndarray, shape (n,)
        Confidence weights ``w_e > 0``.
    visited : ndarray of bool, shape (n,)
        Whether each edge has been traversed.
    """
    if weights.size == 0 or np.all(visited):
        return np.full(weights.size, 1.0 / max(weights.size, 1))
    inv = np.where(visited, 0.0, 1.0 / np.maximum(weights, 1e-300))
    return np.asarray(inv / inv.sum())


class _Areas:
    """Starting and target areas of a connection ``(x_i, x_j)`` and the angle test, as masks."""

    def __init__(
        self, graph: StateGraph, i: int, j: int, cfg: PredictionConfig,
        edges: IntArray | None = None,
    ) -> None:
        d_i = graph.distances(graph.states[i])
        self.in_s = d_i < cfg.start_radius
        self.in_t = graph.distances(graph.states[j]) < cfg.target_radius
        live = graph.live_edges() if edges is None else edges[graph.alive[edges]]
        # only edges leaving nodes near x_i can take part
        live = live[d_i[graph.src[live]] <= cfg.start_radius + graph.max_edge_length + 1e-12]
        ref = (graph.states[j] - graph.states[i]) / graph.scale
        d = (graph.states[graph.dst[live]] - graph.states[graph.src[live]]) / graph.scale
        norm = np.linalg.norm(d, axis=1) * max(float(np.linalg.norm(ref)), 1e-300)
        cos = (d @ ref) / np.maximum(norm, 1e-300)
        self.live = live[cos >= math.cos(cfg.max_angle) - 1e-12]  # aligned live edges
        self.src = graph.src[self.live]
        self.dst = graph.dst[self.live]


def _two_edge_paths(areas: _Areas) -> tuple[IntArray, IntArray]:
    """Aligned paths ``(e_1, e_2)`` from the starting into the target area."""
    first = areas.in_s[areas.src]
    second = areas.in_t[areas.dst]
    e1, mid = areas.live[first], areas.dst[first]
    e2, e2_src = areas.live[second], areas.src[second]
    order = np.argsort(e2_src, kind="stable")
    e2, e2_src = e2[order], e2_src[order]
    lo = np.searchsorted(e2_src, mid, "left")
    hi = np.searchsorted(e2_src, mid, "right")
    count = hi - lo
    p1 = np.repeat(e1, count)
    offsets = np.repeat(lo - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    return p1.astype(np.int64), e2[offsets].astype(np.int64)


class _Updates:
    """Collected updates ``(edge, value, weight)``, applied as one confidence-weighted mean."""

    def __init__(self) -> None:
        self.edges: list[IntArray] = []
        self.values: list[FloatArray] = []
        self.weights: list[FloatArray] = []

    def add(self, edges: IntArray, values: FloatArray, weights: FloatArray) -> None:
        self.edges.append(np.asarray(edges, np.int64))
        self.values.append(np.broadcast_to(values, edges.shape).astype(np.float64))
        self.weights.append(np.asarray(weights, np.float64))

    def apply(self, graph: StateGraph, only: Iterable[int] | None) -> int:
        if not self.edges:
            return 0
        e = np.concatenate(self.edges)
        y = np.concatenate(self.values)
        w = np.concatenate(self.weights)
        keep = ~graph.visited[e]
        if only is not None:
            keep &= np.isin(e, np.fromiter(only, dtype=np.int64))
        e, y, w = e[keep], y[keep], w[keep]
        graph.update_predictions(e, y, w)
        return int(e.size)


def propagate_experience(
    graph: StateGraph, e_cur: int, cfg: PredictionConfig, only: Iterable[int] | None = None
) -> int:
    """Update unvisited edges from the visited edge ``e_cur`` (cases (a)-(d), module docstring).

    Parameters
    ----------
    graph : StateGraph
        The graph; the reward of ``e_cur`` is the experienced one.
    e_cur : int
        The edge just traversed.
    cfg : PredictionConfig
        Radii, angle, ``beta`` and enabled cases.
    only : iterable of int, optional
        Restrict the updates to these edges.

    Returns
    -------
    int
        Number of updates made.
    """
    i, j = int(graph.src[e_cur]), int(graph.dst[e_cur])
    r_cur, t_cur = float(graph.reward[e_cur]), float(graph.time[e_cur])
    areas = _Areas(graph, i, j, cfg)
    ups = _Updates()
    t, vis = graph.time, graph.visited
    if "a" in cfg.cases:
        e = areas.live[areas.in_s[areas.src] & areas.in_t[areas.dst] & (areas.live != e_cur)]
        ups.add(e, np.full(e.size, r_cur), time_similarity(t_cur, t[e], cfg.beta))
    if "b" in cfg.cases or "c" in cfg.cases:
        e1, e2 = _two_edge_paths(areas)
        ok = (e1 != e_cur) & (e2 != e_cur)
        e1, e2 = e1[ok], e2[ok]
        t1, t2 = t[e1], t[e2]
        w = time_similarity(t1 + t2, t_cur, cfg.beta)
        if "b" in cfg.cases:
            m = ~vis[e1] & vis[e2]
            ups.add(e1[m], (r_cur * t1 / (t1 + t2))[m], w[m])
        if "c" in cfg.cases:
            m = vis[e1] & ~vis[e2]
            ups.add(e2[m], (r_cur * t2 / (t1 + t2))[m], w[m])
    if "d" in cfg.cases:
        ep = areas.live[(areas.dst == i) & vis[areas.live]]
        for p, e_p in zip(graph.src[ep], ep, strict=True):
            e = areas.live[(areas.src == p) & areas.in_t[areas.dst] & (areas.live != e_p)]
            t_path = t_cur + t[e_p]
            ups.add(e, np.full(e.size, r_cur + graph.reward[e_p]),
                    time_similarity(t_path, t[e], cfg.beta))
    return ups.apply(graph, only)


def predict_new_edge(
    graph: StateGraph, e_new: int, cfg: PredictionConfig, edges: IntArray | None = None
) -> int:
    """Predict the new edge ``e_new`` from known 1- and 2-edge paths (Sec. 3.4.1).

    Visited edges and visited 2-edge paths from the starting area of ``e_new`` into its target
    area each give the update ``y = r(path)`` with the time-similarity weight of the path.
    ``edges`` (optional) is a superset of the edges near ``e_new`` to search instead of all.

    Returns
    -------
    int
        Number of updates made.
    """
    if graph.visited[e_new]:
        return 0
    areas = _Areas(graph, int(graph.src[e_new]), int(graph.dst[e_new]), cfg, edges)
    t_new = float(graph.time[e_new])
    t, r, vis = graph.time, graph.reward, graph.visited
    ups = _Updates()
    direct = areas.live[areas.in_s[areas.src] & areas.in_t[areas.dst] & vis[areas.live]]
    ups.add(np.full(direct.size, e_new), r[direct], time_similarity(t[direct], t_new, cfg.beta))
    e1, e2 = _two_edge_paths(areas)
    m = vis[e1] & vis[e2]
    e1, e2 = e1[m], e2[m]
    ups.add(np.full(e1.size, e_new), r[e1] + r[e2],
            time_similarity(t[e1] + t[e2], t_new, cfg.beta))
    return ups.apply(graph, None)
