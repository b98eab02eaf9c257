r"""The adaptive state graph ``G = <V, E>`` of thesis Sec. 3.2.1, stored as arrays.

Nodes are sample states ``x_1 .. x_N`` (rows of one array); node 0 is the start ``x^S`` and node 1
the goal ``x^G`` (``V_0 = {x^S, x^G}``, ``E_0`` empty). An edge ``e = (x_i, x_j)`` stores its
transition time ``t(e)`` [s], its reward ``r(e)`` (the prediction until the edge is traversed,
then the experienced reward), the confidence weight ``w_e`` of the prediction (Sec. 3.4) and
whether it was visited. Edges are parallel arrays (an edge list, grown by doubling) with
per-node adjacency lists, so that graphs of ``1e4`` nodes stay fast; a deleted edge is marked
dead and dropped from the adjacency lists; ``max_edge_length`` (the longest edge ever added, in
the metric) bounds the neighborhoods that local searches scan. The metric is the scaled
Euclidean distance ``D(x, y) = |(x - y) / scale|``.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.shapes import check_array
from ocskills.core.types import BoolArray, FloatArray, IntArray

#: How later traversals update an edge's reward and time (``StateGraph.set_experienced``).
EXPERIENCE_UPDATES = ("last", "mean")

#: Index of the start node ``x^S``.
START = 0
#: Index of the goal node ``x^G``.
GOAL = 1


def _grow(arr: np.ndarray, size: int) -> np.ndarray:
    if size <= arr.shape[0]:
        return arr
    new = np.zeros((max(size, 2 * arr.shape[0]), *arr.shape[1:]), dtype=arr.dtype)
    new[: arr.shape[0]] = arr
    return new


class StateGraph:
    """Nodes, edges and the metric of an adaptive state graph (module docstring).

    Parameters
    ----------
    start, goal : array_like, shape (n_x,)
        ``x^S`` and ``x^G``.
    scale : array_like, shape (n_x,), optional
        Per-coordinate scale of the metric (default ones).
    """

    def __init__(self, start: FloatArray, goal: FloatArray, scale: FloatArray | None = None):
        x_s = check_array("start", start, ndim=1)
        x_g = check_array("goal", goal, (x_s.size,))
        self.n_x = int(x_s.size)
        sc = np.ones(self.n_x) if scale is None else check_array("scale", scale, (self.n_x,))
        if np.any(sc <= 0):
            raise ConfigError(f"metric scale must be positive per coordinate, got {sc}")
        self.scale = sc
        self._x = np.zeros((16, self.n_x))
        self.n_nodes = 0
        self._out: list[list[int]] = []
        self._in: list[list[int]] = []
        self.src: IntArray = np.zeros(64, dtype=np.int64)
        self.dst: IntArray = np.zeros(64, dtype=np.int64)
        self.time: FloatArray = np.zeros(64)
        self.reward: FloatArray = np.zeros(64)
        self.weight: FloatArray = np.zeros(64)
        self.visited: BoolArray = np.zeros(64, dtype=bool)
        self.visits: IntArray = np.zeros(64, dtype=np.int64)
        self.alive: BoolArray = np.zeros(64, dtype=bool)
        self.n_edge_slots = 0
        self.max_edge_length = 0.0
        self.add_node(x_s)
        self.add_node(x_g)

    # -- nodes -----------------------------------------------------------------------------
    @property
    def states(self) -> FloatArray:
        """Node states, shape (n_nodes, n_x) (a view)."""
        return self._x[: self.n_nodes]

    def add_node(self, x: FloatArray) -> int:
        """Append the state ``x`` (n_x,) and return its index."""
        xv = check_array("node state", x, (self.n_x,))
        self._x = _grow(self._x, self.n_nodes + 1)
        self._x[self.n_nodes] = xv
        self._out.append([])
        self._in.append([])
        self.n_nodes += 1
        return self.n_nodes - 1

    def distances(self, x: FloatArray) -> FloatArray:
        """``D(x, x_i)`` to every node (n_nodes,)."""
        return np.asarray(np.linalg.norm((self.states - x) / self.scale, axis=1))

    def distance(self, x: FloatArray, y: FloatArray) -> float:
        """``D(x, y)``."""
        return float(np.linalg.norm((x - y) / self.scale))

    def nearest(self, x: FloatArray) -> tuple[int, float]:
        """Index of and distance to the node nearest to ``x``."""
        d = self.distances(x)
        i = int(np.argmin(d))
        return i, float(d[i])

    def within(self, x: FloatArray, radius: float) -> IntArray:
        """Indices of the nodes with ``D(x, x_i) < radius``."""
        return np.flatnonzero(self.distances(x) < radius).astype(np.int64)

    # -- edges -----------------------------------------------------------------------------
    def add_edge(self, i: int, j: int, time: float, reward: float, weight: float) -> int:
        """Add the unvisited edge ``(x_i, x_j)``: predicted ``reward``, confidence ``weight``.

        Raises
        ------
        ConfigError
            For a self loop, an unknown node or a transition time ``<= 0``.
        """
        if not (0 <= i < self.n_nodes and 0 <= j < self.n_nodes) or i == j:
            raise ConfigError(f"edge ({i}, {j}) needs two distinct nodes of 0..{self.n_nodes - 1}")
        if not (np.isfinite(time) and time > 0 and np.isfinite(reward)):
            raise ConfigError(f"edge ({i}, {j}) needs time > 0 and a finite reward")
        e = self.n_edge_slots
        for name in ("src", "dst", "time", "reward", "weight", "visited", "visits", "alive"):
            setattr(self, name, _grow(getattr(self, name), e + 1))
        self.src[e], self.dst[e] = i, j
        self.time[e], self.reward[e], self.weight[e] = time, reward, weight
        self.visited[e], self.visits[e], self.alive[e] = False, 0, True
        self._out[i].append(e)
        self._in[j].append(e)
        self.n_edge_slots += 1
        self.max_edge_length = max(self.max_edge_length, self.distance(self._x[i], self._x[j]))
        return e

    def _check_edge(self, e: int) -> None:
        if not (0 <= e < self.n_edge_slots and self.alive[e]):
            raise UnknownNameError("edge", str(e), [str(k) for k in self.live_edges()[:20]])

    def delete_edge(self, e: int) -> None:
        """Delete edge ``e`` (a failed traversal, Sec. 3.3.1)."""
        self._check_edge(e)
        self.alive[e] = False
        self._out[int(self.src[e])].remove(e)
        self._in[int(self.dst[e])].remove(e)

    def set_experienced(self, e: int, reward: float, time: float, mode: str = "last") -> None:
        """Store an experienced traversal of edge ``e``: its ``reward`` and ``time`` [s].

        The first traversal replaces the prediction (Sec. 3.3.1). Later ones, which start from
        a slightly different state, replace it again (``mode="last"``) or enter the running
        mean of all traversals, ``r <- r + (r_k - r) / k`` at the ``k``-th (``mode="mean"``;
        the time likewise).

        Raises
        ------
        ConfigError
            For a ``mode`` other than ``"last"`` and ``"mean"``, or an unknown edge.
        """
        self._check_edge(e)
        if mode not in EXPERIENCE_UPDATES:
            raise ConfigError(f"mode must be one of {EXPERIENCE_UPDATES}, got {mode!r}")
        k = int(self.visits[e]) + 1
        if mode == "mean" and k > 1:
            self.reward[e] += (float(reward) - self.reward[e]) / k
            self.time[e] += (float(time) - self.time[e]) / k
        else:
            self.reward[e], self.time[e] = float(reward), float(time)
        self.visited[e], self.visits[e] = True, k

    def update_prediction(self, e: int, value: float, similarity: float) -> None:
        """Confidence-weighted update of an unvisited edge's prediction (Sec. 3.4).

        ``r_hat <- (w_e r_hat + w value) / (w_e + w)``, then ``w_e <- w_e + w``.
        """
        w_e = self.weight[e]
        self.reward[e] = (w_e * self.reward[e] + similarity * value) / (w_e + similarity)
        self.weight[e] = w_e + similarity

    def update_predictions(self, edges: IntArray, values: FloatArray, weights: FloatArray) -> None:
        """All updates ``(edges[k], values[k], weights[k])`` at once (the mean is order-free).

        ``r_hat_e <- (w_e r_hat_e + sum_k w_k y_k) / (w_e + sum_k w_k)``, ``w_e += sum_k w_k``.
        """
        if edges.size == 0:
            return
        num = np.zeros(self.n_edge_slots)
        den = np.zeros(self.n_edge_slots)
        np.add.at(num, edges, weights * values)
        np.add.at(den, edges, weights)
        hit = np.flatnonzero(den > 0)
        w_e = self.weight[hit]
        self.reward[hit] = (w_e * self.reward[hit] + num[hit]) / (w_e + den[hit])
        self.weight[hit] = w_e + den[hit]

    def live_edges(self) -> IntArray:
        """Indices of the edges that were not deleted."""
        return np.flatnonzero(self.alive[: self.n_edge_slots]).astype(np.int64)

    def out_edges(self, i: int) -> list[int]:
        """Live edges leaving node ``i``."""
        return list(self._out[i])

    def in_edges(self, j: int) -> list[int]:
        """Live edges entering node ``j``."""
        return list(self._in[j])

    def out_degree(self) -> IntArray:
        """Number of live outgoing edges per node (n_nodes,)."""
        return np.array([len(o) for o in self._out], dtype=np.int64)

    def find_edge(self, i: int, j: int) -> int | None:
        """A live edge ``(x_i, x_j)``, or ``None``."""
        for e in self._out[i]:
            if self.dst[e] == j:
                return e
        return None

    def edge_direction(self, e: int) -> FloatArray:
        """``(x_j - x_i) / scale`` of edge ``e`` (n_x,)."""
        return (self._x[self.dst[e]] - self._x[self.src[e]]) / self.scale

    @property
    def n_edges(self) -> int:
        """Number of live edges."""
        return int(np.count_nonzero(self.alive[: self.n_edge_slots]))
