r"""Value iteration on an adaptive state graph, vectorized over the edges (thesis Sec. 3.2.1).

.. math:: V(x_i) = \max\Big(\max_{e = (x_i, x_j) \in E} r(e) + \gamma_e V(x_j),\;
          \max_{c \in C_i} \rho_c\Big), \qquad V(x_T) = v_T \text{ at terminal nodes}

with ``gamma_e = gamma`` per edge (the thesis' ``R = sum_i gamma^(i-1) r(e_i)``) or
``gamma_e = gamma^t(e)`` (discounting in time), and ``C_i`` the virtual exploration edges of node
``i`` (Sec. 3.3.1), worth their estimated reward-to-goal ``rho_c``. Values start at ``-inf``
(no known way to the goal) and grow monotonically; without positive-reward cycles the values are
exact after at most ``N + 1`` sweeps (Bellman-Ford), with discounting they converge
geometrically; both are bounded by ``max_iterations``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.types import FloatArray, IntArray


class ValueResult(NamedTuple):
    """Values and greedy actions of value iteration.

    Attributes
    ----------
    values : ndarray, shape (n_nodes,)
        ``V(x_i)``; ``-inf`` where neither the goal nor an exploration edge is reachable.
    action : ndarray of int, shape (n_nodes,)
        Greedy action per node: an edge index ``< n_edges`` into the given arrays, ``n_edges + c``
        for exploration edge ``c``, ``-1`` at terminal nodes and nodes without a finite value.
    iterations : int
        Number of sweeps.
    """

    values: FloatArray
    action: IntArray
    iterations: int


def _segment_max(
    n: int, src: IntArray, q: FloatArray, order: IntArray, starts: IntArray
) -> FloatArray:
    out = np.full(n, -np.inf)
    if src.size:
        out[src[order[starts]]] = np.maximum.reduceat(q[order], starts)
    return out


def value_iteration(
    n_nodes: int,
    src: IntArray,
    dst: IntArray,
    reward: FloatArray,
    discount: FloatArray,
    terminal_value: FloatArray,
    exit_src: IntArray | None = None,
    exit_value: FloatArray | None = None,
    tol: float = 1e-10,
    max_iterations: int | None = None,
) -> ValueResult:
    """Optimal values of the graph MDP (module docstring).

    Parameters
    ----------
    n_nodes : int
        Number of nodes.
    src, dst : ndarray of int, shape (n_edges,)
        Edge end points.
    reward, discount : ndarray, shape (n_edges,)
        ``r(e)`` and ``gamma_e`` in ``(0, 1]``.
    terminal_value : ndarray, shape (n_nodes,)
        ``v_T`` at terminal nodes (they take no edges), NaN at the others.
    exit_src : ndarray of int, shape (n_exits,), optional
        Nodes of the virtual exploration edges.
    exit_value : ndarray, shape (n_exits,), optional
        Their estimated rewards-to-goal ``rho_c``.
    tol : float
        Convergence threshold on the largest value change.
    max_iterations : int, optional
        Sweep bound (default ``n_nodes + 2``, plus ``log(tol / D) / log(gamma_max)`` with
        discounting, ``D`` a bound on the values' initial error: see ``_default_sweeps``).

    Raises
    ------
    ConfigError
        For inconsistent array sizes, discounts outside ``(0, 1]`` or NaN rewards.
    SolverError
        If the values still change after ``max_iterations`` sweeps (a positive-reward cycle
        without discounting).
    """
    m = src.size
    if not (dst.size == reward.size == discount.size == m and terminal_value.size == n_nodes):
        raise ConfigError("src, dst, reward and discount need one entry per edge; "
                          "terminal_value one per node")
    if m and (np.any(src < 0) or np.any(src >= n_nodes) or np.any(dst < 0)
              or np.any(dst >= n_nodes)):
        raise ConfigError(f"edge end points must be node indices 0..{n_nodes - 1}")
    if np.any(np.isnan(reward)) or np.any(~(discount > 0)) or np.any(discount > 1):
        raise ConfigError("rewards must not be NaN and discounts must lie in (0, 1]")
    xs = np.zeros(0, dtype=np.int64) if exit_src is None else np.asarray(exit_src, np.int64)
    xv = np.zeros(0) if exit_value is None else np.asarray(exit_value, np.float64)
    if xs.size != xv.size:
        raise ConfigError("exit_src and exit_value need one entry per exploration edge")
    terminal = ~np.isnan(terminal_value)
    keep = ~terminal[src]
    e_src, e_dst, e_r, e_g = src[keep], dst[keep], reward[keep], discount[keep]
    x_keep = ~terminal[xs]
    base = np.full(n_nodes, -np.inf)
    if xs.size:
        np.maximum.at(base, xs[x_keep], xv[x_keep])
    base[terminal] = terminal_value[terminal]
    order = np.argsort(e_src, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(e_src[order]) != 0]) if e_src.size else order
    if max_iterations is None:
        max_iterations = _default_sweeps(n_nodes, e_r, discount, base, tol)
    values = base.copy()
    for it in range(1, max_iterations + 1):
        q = e_r + e_g * values[e_dst]
        new = np.maximum(base, _segment_max(n_nodes, e_src, q, order, starts))
        finite = np.isfinite(new)
        changed = (np.isfinite(values) != finite) | (
            finite & (np.abs(new - np.where(np.isfinite(values), values, 0.0)) > tol)
        )
        values = new
        if not np.any(changed):
            return ValueResult(values, _greedy(values, src, dst, reward, discount, terminal,
                                               xs, xv), it)
    raise SolverError(
        f"value iteration did not converge in {max_iterations} sweeps over {n_nodes} nodes "
        "(a cycle of positive reward without discounting?); use gamma < 1"
    )


def _default_sweeps(
    n_nodes: int, reward: FloatArray, discount: FloatArray, base: FloatArray, tol: float
) -> int:
    r"""Sweep bound ``n_nodes + 2 + ceil(log(tol / D) / log(gamma_max))`` (module docstring).

    Every value, before and at the fixed point, is the return of a path, so
    ``|V| <= B + R / (1 - gamma_max)`` with ``B`` the largest finite ``|base|`` (terminal and
    exploration values) and ``R`` the largest ``|r(e)|``; the error of any iterate is at most
    ``D = 2 (B + R / (1 - gamma_max))`` and shrinks by ``gamma_max`` per sweep once every
    reachable value is finite (after at most ``n_nodes`` sweeps). Undiscounted: ``n_nodes + 2``.
    """
    g_max = float(discount.max()) if discount.size else 1.0
    if g_max >= 1.0:
        return n_nodes + 2
    finite = base[np.isfinite(base)]
    b = float(np.abs(finite).max()) if finite.size else 0.0
    r = float(np.abs(reward).max()) if reward.size else 0.0
    d = 2.0 * (b + r / (1.0 - g_max))
    t = max(tol, 1e-300)
    return n_nodes + 2 + (math.ceil(math.log(t / d) / math.log(g_max)) if d > t else 0)


def _greedy(
    values: FloatArray,
    src: IntArray,
    dst: IntArray,
    reward: FloatArray,
    discount: FloatArray,
    terminal: np.ndarray,
    xs: IntArray,
    xv: FloatArray,
) -> IntArray:
    """Greedy action per node (see :class:`ValueResult`)."""
    n = values.size
    q = np.concatenate([reward + discount * values[dst], xv])
    owner = np.concatenate([src, xs])
    action = np.full(n, -1, dtype=np.int64)
    ok = np.isfinite(q) & ~terminal[owner]
    idx = np.flatnonzero(ok)
    if idx.size:
        order = idx[np.lexsort((-q[idx], owner[idx]))]
        first = np.r_[True, np.diff(owner[order]) != 0]
        action[owner[order[first]]] = order[first]
    return action
