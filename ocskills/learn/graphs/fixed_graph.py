r"""The graph learner on a given node set, without exploration or refinement (thesis Sec. 3.4.2).

To isolate reward prediction from the exploration schemes, the thesis learns on a graph of
uniformly sampled nodes: :class:`FixedGraphAgent` inserts the given nodes (each connected by the
local controller to its neighbors, with the controller's reward estimates) and then only acts:
every episode follows the greedy policy of the current predictions (epsilon-greedy with
``AsgConfig.epsilon``), re-planning whenever a traversal brings an unpredicted reward. No node is
added, except where a traversal fails and ends away from every node.

:func:`edge_outcomes` executes every live edge once from its source node in the environment (an
execution that reaches the goal region is an edge to ``x^G``); on these outcomes
:func:`optimal_return` is the optimum on the graph (value iteration) and :func:`greedy_return`
the return of the agent's current greedy policy, both without acting in the environment.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ocskills.control.local.local_plan import LocalController
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import BoolArray, FloatArray, IntArray
from ocskills.learn.graphs.agent import GraphAgent, state_check
from ocskills.learn.graphs.config import AsgConfig
from ocskills.learn.graphs.environment import execute_controls
from ocskills.learn.graphs.state_graph import GOAL, START
from ocskills.learn.graphs.value_iteration import value_iteration
from ocskills.tasks.base import EpisodicTask

#: The phase of a :class:`FixedGraphAgent`: neither exploration nor refinement.
FIXED_PHASE = "fixed"


class FixedGraphAgent(GraphAgent):
    """RL on the graph over ``nodes`` plus ``x^S`` and ``x^G`` (module docstring).

    Parameters
    ----------
    task, controller, config, start, goal, scale, rng
        As for :class:`~ocskills.learn.graphs.agent.GraphAgent`.
    nodes : array_like, shape (n_nodes, n_x)
        The sample states, each a finite state inside the task's state bounds and outside its
        obstacles.

    Raises
    ------
    ShapeError, NonFiniteError, BoundsError, ConfigError
        As for :class:`~ocskills.learn.graphs.agent.GraphAgent`, and for nodes that are not
        finite ``(n, n_x)`` states inside the task's state bounds.
    """

    def __init__(
        self,
        task: EpisodicTask,
        controller: LocalController,
        nodes: FloatArray,
        config: AsgConfig | None = None,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        scale: FloatArray | None = None,
        rng: SeedLike = None,
    ) -> None:
        super().__init__(task, controller, config, start, goal, scale, rng)
        xs = check_array("nodes", nodes, (None, task.n_x))
        self.queue.items.clear()
        self.phase = FIXED_PHASE
        for k, x in enumerate(xs):
            self._add_node(state_check(task, f"nodes[{k}]", x))

    @property
    def visited_fraction(self) -> float:
        """Fraction of the live edges traversed at least once."""
        live = self.graph.live_edges()
        return float(np.mean(self.graph.visited[live])) if live.size else 0.0


class EdgeOutcomes(NamedTuple):
    """What executing each edge slot from its source node gives (dead slots: ``ok`` false).

    Attributes
    ----------
    dst : ndarray of int, shape (n_edge_slots,)
        The node reached: the edge's target, or ``x^G`` if the execution reached the goal.
    reward : ndarray, shape (n_edge_slots,)
        Experienced reward.
    time : ndarray, shape (n_edge_slots,)
        Experienced duration [s].
    ok : ndarray of bool, shape (n_edge_slots,)
        Live edges whose execution arrives (at the target or the goal).
    """

    dst: IntArray
    reward: FloatArray
    time: FloatArray
    ok: BoolArray


def edge_outcomes(agent: GraphAgent) -> EdgeOutcomes:
    """Execute every live edge's plan once from its source node (the agent is not changed)."""
    g, cfg = agent.graph, agent.config
    n = g.n_edge_slots
    dst, reward = g.dst[:n].copy(), np.zeros(n)
    time, ok = np.ones(n), np.zeros(n, dtype=bool)
    for e in g.live_edges():
        x0 = g.states[g.src[e]]
        plan = agent.controller.plan(x0, g.states[g.dst[e]])
        if plan is None:
            continue
        trav = execute_controls(agent.task, x0, plan.controls)
        reward[e], time[e] = trav.reward, max(trav.time, 1e-9)
        if trav.terminated:
            dst[e], ok[e] = GOAL, True
        else:
            ok[e] = g.distance(trav.final_state, g.states[g.dst[e]]) <= cfg.arrival_tolerance
    return EdgeOutcomes(dst, reward, time, ok)


def optimal_return(agent: GraphAgent, outcomes: EdgeOutcomes) -> float:
    """``V(x^S) - r^goal`` on the executed edges: the best return for ``gamma = 1``.

    ``-inf`` if no path reaches the goal.
    """
    cfg, g = agent.config, agent.graph
    e = np.flatnonzero(outcomes.ok)
    t = outcomes.time[e]
    disc = cfg.gamma**t if cfg.discount_mode == "time" else np.full(e.size, cfg.gamma)
    tv = np.full(g.n_nodes, np.nan)
    tv[GOAL] = cfg.goal_reward
    res = value_iteration(g.n_nodes, g.src[e], outcomes.dst[e], outcomes.reward[e],
                          np.asarray(disc), tv)
    return float(res.values[START] - cfg.goal_reward)


def greedy_return(agent: GraphAgent, outcomes: EdgeOutcomes) -> float:
    """The return of the agent's current greedy policy from ``x^S`` on the executed edges.

    Follows the acting policy's edges (:meth:`GraphAgent.plan`), each worth its executed reward
    (an edge added by experience, beyond ``outcomes``, its experienced one), until ``x^G``;
    ``-inf`` if the policy does not reach the goal within ``n_nodes`` edges.
    """
    g = agent.graph
    action = agent.plan().action
    node, total = START, 0.0
    for _ in range(g.n_nodes):
        e = int(action[node])
        if e < 0:
            return -np.inf
        known = e < outcomes.ok.size and outcomes.ok[e]
        total += float(outcomes.reward[e] if known else g.reward[e])
        node = int(outcomes.dst[e] if known else g.dst[e])
        if node == GOAL:
            return total
    return -np.inf
