r"""Reference optimum of the 3-link arm task on a joint grid (the known-map planner of ch3-arm3).

Dijkstra on the ``n^3`` grid of spacing ``h`` over the joint box with the 26 neighbor moves at
full joint speed (each takes ``h / v_max`` seconds, the joints move together), the true obstacles
(a move is allowed if both ends and its midpoint are collision-free) and the true step cost,

.. math:: c(q_a \to q_b) = \frac{h}{v_{max}}\Big(c_{time} + w_{com}\,
          \frac{p(q_a) + p(q_b)}{2}\Big),

``p`` the CoM penalty of :class:`~ocskills.tasks.arm3_reach.Arm3Reach`. The cheapest grid path
from the start to a cell whose tip lies in the goal disc approximates the task's optimal return
from above (cost within ``O(h)``); it uses the full map, which no learner has. Blocking the slot
(:func:`blocked_slot`) gives the best route around the wall instead, so the two costs show which
route the reward favours (Sec. 3.5.2: around the obstacle is worse than through the passage).
:func:`widest_route` measures how narrow the routes are in joint space: the largest clearance
(distance to the nearest configuration in collision) that a route can keep everywhere, to
compare with the graph learner's rejection radius ``theta_min`` and successor step.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import NamedTuple

import numpy as np
from scipy.ndimage import distance_transform_edt, label
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import BoolArray, FloatArray
from ocskills.tasks.arm3_reach import Arm3Reach


class GridRoute(NamedTuple):
    """Cheapest grid path.

    Attributes
    ----------
    cost : float
        Its cost (``inf`` if the goal disc is unreachable on the grid).
    path : ndarray, shape (n, 3)
        Configurations [rad] from the start cell to the goal cell (empty if unreachable).
    """

    cost: float
    path: FloatArray


def blocked_slot(task: Arm3Reach) -> Arm3Reach:
    """The task with the wall's slot (between its first two boxes) filled by a box."""
    (x0, x1, _, z_lo), (_, _, z_hi, _) = task.obstacles[0], task.obstacles[1]
    plug = (x0, x1, z_lo - 0.01, z_hi + 0.01)
    return dataclasses.replace(task, obstacles=(*task.obstacles, plug))


def joint_grid(task: Arm3Reach, spacing: float) -> tuple[FloatArray, tuple[int, ...], BoolArray]:
    """The grid of spacing ``spacing`` [rad] over the joint box: points (n, 3), shape, free (n,).

    Raises
    ------
    ConfigError
        For a spacing outside [0.04, 1] rad (finer grids need gigabytes of memory).
    """
    if not 0.04 <= spacing <= 1.0:
        raise ConfigError(f"grid spacing must lie in [0.04, 1] rad, got {spacing}")
    lo, hi = task.state_bounds
    axes = [np.arange(a, b + 1e-9, spacing) for a, b in zip(lo, hi, strict=True)]
    shape = tuple(len(a) for a in axes)
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return q, shape, ~task.in_collision_many(q)


def start_and_goal_cells(task: Arm3Reach, q: FloatArray, free: BoolArray
                         ) -> tuple[int, BoolArray]:
    """The grid point nearest to the start (max-norm) and the free points with the tip in the goal.

    ``q`` (n, 3) and ``free`` (n,) as from :func:`joint_grid`; returns the start index and the
    goal mask (n,).
    """
    start = int(np.argmin(np.max(np.abs(q - np.asarray(task.start)), axis=1)))
    tips = task.joint_points_many(q)[:, -1]
    goal = free & (np.linalg.norm(tips - np.asarray(task.goal), axis=1) <= task.goal_radius)
    return start, np.asarray(goal)


def grid_optimum(task: Arm3Reach, spacing: float = 0.1) -> GridRoute:
    """Cheapest grid route of ``task`` (module docstring), grid spacing ``spacing`` [rad].

    Raises
    ------
    ConfigError
        For a spacing outside [0.04, 1] rad (finer grids need gigabytes of memory).
    """
    q, shape, free = joint_grid(task, spacing)
    penalty = task.com_penalty_many(q)
    index = np.arange(q.shape[0]).reshape(shape)
    cells = np.stack(np.unravel_index(np.arange(q.shape[0]), shape), axis=-1)
    dt = spacing / task.max_joint_speed
    src, dst, cost = [], [], []
    for move in itertools.product((-1, 0, 1), repeat=3):
        if move == (0, 0, 0):
            continue
        nxt = cells + np.asarray(move)
        inside = np.all((nxt >= 0) & (nxt < np.asarray(shape)), axis=1)
        a = np.flatnonzero(inside)
        b = index[nxt[inside, 0], nxt[inside, 1], nxt[inside, 2]]
        ok = free[a] & free[b]
        a, b = a[ok], b[ok]
        ok = ~task.in_collision_many(0.5 * (q[a] + q[b]))
        a, b = a[ok], b[ok]
        src.append(a)
        dst.append(b)
        cost.append(dt * (task.time_cost + task.com_weight * 0.5 * (penalty[a] + penalty[b])))
    n = q.shape[0]
    graph = coo_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))),
                       shape=(n, n)).tocsr()
    start, goal_mask = start_and_goal_cells(task, q, free)
    dist, pred = dijkstra(graph, indices=start, return_predecessors=True)
    goal = np.flatnonzero(goal_mask)
    if goal.size == 0 or not np.any(np.isfinite(dist[goal])):
        return GridRoute(float("inf"), np.zeros((0, 3)))
    k = int(goal[np.argmin(dist[goal])])
    path = [k]
    while path[-1] != start:
        path.append(int(pred[path[-1]]))
    return GridRoute(float(dist[k]), q[path[::-1]])


def widest_route(task: Arm3Reach, spacing: float = 0.05) -> float:
    r"""Joint-space width [rad] of the widest route from the start into the goal disc.

    The clearance of a configuration is its Euclidean distance in joint space (the graph
    learner's metric) to the nearest configuration in collision, here to the nearest colliding
    point of the grid of spacing ``spacing`` over the joint box (exact Euclidean distance
    transform; points beyond the box count as free). The width is the bottleneck

    .. math:: w = \max_{\text{routes}} \min_{q \in \text{route}} c(q)

    over the 26-connected grid routes from the start cell to a free cell with the tip in the
    goal disc (0 if there is none). A ball of radius ``w`` fits through the narrowest place of
    the best route; the graph learner's rejection radius ``theta_min`` and its successor step
    compare with it.

    Raises
    ------
    ConfigError
        For a spacing outside [0.04, 1] rad.
    """
    q, shape, free = joint_grid(task, spacing)
    padded = np.pad(free.reshape(shape), 1, constant_values=True)
    clear = (distance_transform_edt(padded) * spacing)[1:-1, 1:-1, 1:-1].ravel()
    start, goal = start_and_goal_cells(task, q, free)
    levels = np.unique(clear[free & (clear <= clear[start])])
    best, low, high = 0.0, 0, levels.size - 1
    while low <= high:  # the largest level whose free set still connects start and goal
        mid = (low + high) // 2
        labels, _ = label((clear >= levels[mid]).reshape(shape), structure=np.ones((3, 3, 3)))
        lab = labels.ravel()
        if np.any(lab[goal] == lab[start]):
            best, low = float(levels[mid]), mid + 1
        else:
            high = mid - 1
    return best
