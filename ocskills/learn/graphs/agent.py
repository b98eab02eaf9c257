r"""RL with local controllers on an adaptive state graph (thesis ch. 3, Sec. 3.2.2).

:class:`GraphAgent` is a thin stateful layer over the graph (:mod:`.state_graph`), value
iteration (:mod:`.value_iteration`), exploration (:mod:`.exploration`), refinement
(:mod:`.refinement`) and reward prediction (:mod:`.reward_prediction`). Episodes start at ``x^S``;
at each node the agent follows the greedy action of the current values. In the initial
exploration phase the ``k`` best candidates of the queue are virtual exploration edges; taking one
executes its control law and inserts the reached state as a new node, connected by local
controllers to its neighbors. A traversal replaces an edge's prediction by the experienced
reward, or deletes the edge if it does not arrive. Values are re-planned whenever nodes, edges or
an unpredicted reward arrive. The phase ends once the goal has actually been reached and no
candidate scores above the best known path (if the queue runs dry or the exploration finds no
solution within ``resolution_time``, a finer resolution is used); then refinement inserts nodes
between epsilon-greedy episodes (Sec. 3.3.2). If failed traversals delete the last path to the
goal during refinement, the agent explores again.
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import numpy as np

from ocskills.control.local.local_plan import LocalController, LocalPlan
from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import check_array, check_in_bounds
from ocskills.core.types import FloatArray
from ocskills.learn.graphs.config import AsgConfig
from ocskills.learn.graphs.environment import Traversal, execute_controls, simulate_model
from ocskills.learn.graphs.exploration import (
    Candidate,
    ExplorationQueue,
    constant_control_laws,
)
from ocskills.learn.graphs.refinement import selection_probabilities, vary_control_law
from ocskills.learn.graphs.reward_prediction import (
    confidence_probabilities,
    predict_new_edge,
    propagate_experience,
)
from ocskills.learn.graphs.state_graph import GOAL, START, StateGraph
from ocskills.learn.graphs.value_iteration import ValueResult, value_iteration
from ocskills.tasks.base import EpisodicTask


class Episode(NamedTuple):
    """One training episode.

    Attributes
    ----------
    reward : float
        Sum of the environment's rewards.
    time : float
        Simulated duration [s].
    reached_goal : bool
        Whether the goal was reached.
    training_time : float
        Total training time at its end [s].
    """

    reward: float
    time: float
    reached_goal: bool
    training_time: float


def state_check(task: EpisodicTask, name: str, x: FloatArray) -> FloatArray:
    """``x`` as a finite (n_x,) state inside the task's bounds and outside its obstacles.

    Raises
    ------
    ShapeError, NonFiniteError, BoundsError
        For a state of the wrong shape, not finite or outside the state bounds.
    ConfigError
        For a state inside an obstacle (the task's ``in_collision``, if it has one).
    """
    lo, hi = task.state_bounds
    xv = check_in_bounds(name, check_array(name, x, (task.n_x,)), lo, hi)
    in_collision = getattr(task, "in_collision", None)
    if callable(in_collision) and in_collision(xv):
        raise ConfigError(f"{name} {xv} lies inside an obstacle of task {task.name!r}")
    return xv


def default_goal(task: EpisodicTask) -> FloatArray:
    """``x^G`` of a task: its ``goal_state``, or its ``goal`` if that is a full state.

    Raises
    ------
    ConfigError
        If the task names no goal state (pass ``goal`` to the agent).
    """
    for name in ("goal_state", "goal"):
        g = getattr(task, name, None)
        if g is not None and np.asarray(g).shape == (task.n_x,):
            return np.asarray(g, dtype=np.float64)
    raise ConfigError(f"task {task.name!r} has no goal state of size {task.n_x}; pass goal=")


class GraphAgent:
    """RL with adaptive state graphs on an episodic task (module docstring).

    Parameters
    ----------
    task : EpisodicTask
        Environment (``transition``, costs, ``terminated`` as the known goal region) and the
        approximate model ``f_hat = task.dynamics``.
    controller : LocalController
        Local controller for the edges (its ``dt`` must be the task's).
    config : AsgConfig
        Options.
    start, goal : array_like, shape (n_x,), optional
        ``x^S`` (default the task's initial state) and ``x^G`` (default :func:`default_goal`).
    scale : array_like, shape (n_x,), optional
        Metric scale of the graph.
    rng : seed or Generator
        Randomness of the control laws and of refinement.

    Raises
    ------
    NonFiniteError, ShapeError, BoundsError
        For a start or goal that is not a finite state inside the task's state bounds.
    ConfigError
        For a start or goal inside an obstacle, or a controller with another time step.
    """

    def __init__(
        self,
        task: EpisodicTask,
        controller: LocalController,
        config: AsgConfig | None = None,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        scale: FloatArray | None = None,
        rng: SeedLike = None,
    ) -> None:
        self.task, self.controller = task, controller
        self.config = AsgConfig() if config is None else config
        if abs(controller.dt - task.dt) > 1e-12:
            raise ConfigError(f"controller dt {controller.dt} differs from task dt {task.dt}")
        self.rng = make_rng(rng)
        x_s = task.initial_state(self.rng) if start is None else start
        self.start = state_check(task, "start", x_s)
        self.goal = state_check(task, "goal", default_goal(task) if goal is None else goal)
        self.graph = StateGraph(self.start, self.goal, scale)
        self.queue = ExplorationQueue()
        self.visited_nodes: set[int] = set()
        self.phase = "explore"
        self.level = 0
        self._level_since = 0.0
        self.training_time = 0.0
        #: Training time [s] at the end of the initial exploration phase (``None`` before).
        self.exploration_end: float | None = None
        #: Whether a traversal has actually reached the goal (Sec. 3.2.2: only then refinement).
        self.goal_reached = False
        self.episodes: list[Episode] = []
        self._dirty = True
        self._values: ValueResult | None = None
        self._real: ValueResult | None = None
        self._exits = np.zeros(0, dtype=np.int64)
        self.n_traversals = 0
        self._visit(START)

    # -- derived quantities ------------------------------------------------------------------
    @property
    def theta(self) -> float:
        """Current rejection radius ``theta_min`` (halved per finer resolution)."""
        return self.config.theta_min * 0.5**self.level

    def _steps(self) -> int:
        return max(1, self.config.successor_steps // 2**self.level)

    def prior_reward(self, plan: LocalPlan) -> float:
        """The local controller's reward estimate of a plan: ``-time_reward t``."""
        return -self.config.time_reward * plan.duration

    def _discount(self, time: FloatArray) -> FloatArray:
        if self.config.discount_mode == "time":
            return np.asarray(self.config.gamma**time)
        return np.full(time.size, self.config.gamma)

    def _solve(self, reverse: bool = False, with_exits: bool = False) -> ValueResult:
        g = self.graph
        live = g.live_edges()
        src, dst = g.src[live], g.dst[live]
        tv = np.full(g.n_nodes, np.nan)
        if reverse:
            src, dst = dst, src
            tv[START] = 0.0
        else:
            tv[GOAL] = self.config.goal_reward
        xs, xv = None, None
        if with_exits and len(self.queue):
            forward = self._solve(reverse=True).values
            self._exits, _ = self.queue.best(forward, self.config.k_best)
            xs, xv = self.queue.exits(self._exits)
        res = value_iteration(g.n_nodes, src, dst, g.reward[live], self._discount(g.time[live]),
                              tv, xs, xv)
        n_live = live.size
        action = np.full(g.n_nodes, -1, dtype=np.int64)
        on_edge = (res.action >= 0) & (res.action < n_live)
        action[on_edge] = live[res.action[on_edge]]
        on_exit = res.action >= n_live
        action[on_exit] = -2 - (res.action[on_exit] - n_live)
        return ValueResult(res.values, action, res.iterations)

    def plan(self) -> ValueResult:
        """Re-run value iteration if the graph changed; the values used for acting.

        Actions: an edge index ``>= 0``; ``-2 - c`` for the exploration edge of the ``c``-th
        selected candidate; ``-1`` none.
        """
        if self._dirty or self._values is None or self._real is None:
            self._exits = np.zeros(0, dtype=np.int64)
            self._real = self._solve()
            explore = self.phase == "explore"
            self._values = self._solve(with_exits=True) if explore else self._real
            self._dirty = False
        return self._values

    @property
    def best_path_value(self) -> float:
        """Value of the start on the real edges (``-inf`` before the goal was reached)."""
        self.plan()
        assert self._real is not None
        return float(self._real.values[START])

    # -- graph growth ------------------------------------------------------------------------
    def _connect(self, n: int) -> list[int]:
        g, new = self.graph, []
        for m in g.within(g.states[n], self.config.connect_radius):
            m = int(m)
            if m == n:
                continue
            for a, b in ((n, m), (m, n)):
                if a == GOAL or g.find_edge(a, b) is not None:
                    continue
                plan = self.controller.plan(g.states[a], g.states[b])
                if plan is not None:
                    w0 = self.config.prediction.initial_weight
                    new.append(g.add_edge(a, b, plan.duration, self.prior_reward(plan), w0))
        if self.config.use_prediction and new:
            # edges that can reach the areas of the new edges leave nodes within this radius
            pc = self.config.prediction
            reach = self.config.connect_radius + pc.start_radius + g.max_edge_length
            live = g.live_edges()
            near = g.distances(g.states[n]) <= reach + 1e-12
            local = live[near[g.src[live]] & g.visited[live]]
            local = np.concatenate([local, np.asarray(new, dtype=np.int64)])
            for e in new:
                predict_new_edge(g, e, pc, local)
        self._dirty = True
        return new

    def _add_node(self, x: FloatArray) -> int:
        n = self.graph.add_node(x)
        self._connect(n)
        return n

    def _candidates_of(self, i: int) -> None:
        """Successor candidates of node ``i`` under ``f_hat`` into the queue (Sec. 3.3.1)."""
        task, g = self.task, self.graph
        lo, hi = task.control_bounds
        s_lo, s_hi = task.state_bounds
        laws = constant_control_laws(self.rng, lo, hi, self.config.n_successors)
        x_i = g.states[i]
        for u in laws:
            controls = np.tile(u, (self._steps(), 1))
            x = simulate_model(task, x_i, controls)
            if np.any(x < s_lo) or np.any(x > s_hi) or g.nearest(x)[1] < self.theta:
                continue
            q = self.queue.states()
            if q.size and np.min(np.linalg.norm((q - x) / g.scale, axis=1)) < self.theta:
                continue
            # a candidate in the goal region ends the episode there: worth r^goal (Sec. 3.2.1)
            done = task.terminated(x)
            to_goal = self.config.goal_reward if done else self._direct_to_goal(x)
            edge = -self.config.time_reward * controls.shape[0] * task.dt
            self.queue.items.append(Candidate(x, i, controls, edge, to_goal))
        self._dirty = True

    def _direct_to_goal(self, x: FloatArray) -> float:
        plan = self.controller.plan(x, self.goal)
        if plan is None:
            return -np.inf
        return self.prior_reward(plan) + self.config.goal_reward

    def _visit(self, i: int) -> None:
        """Successor candidates of every node the agent visits while exploring (Sec. 3.3.1)."""
        if i not in self.visited_nodes and i != GOAL and self.phase == "explore":
            self.visited_nodes.add(i)
            self._candidates_of(i)

    # -- acting ------------------------------------------------------------------------------
    def _interact(self, x: FloatArray, controls: FloatArray) -> Traversal:
        trav = execute_controls(self.task, x, controls)
        self.training_time += trav.time
        self.n_traversals += 1
        return trav

    def _arrive(self, x: FloatArray) -> int:
        """The node the agent is at after ending in ``x`` (a new node if none is close)."""
        i, d = self.graph.nearest(x)
        return i if d <= self.config.arrival_tolerance else self._add_node(x)

    def _record(self, a: int, b: int, trav: Traversal) -> None:
        """Store an experienced connection ``a -> b`` (adding the edge if needed).

        The values are re-planned if the edge is new or its reward differs from the prediction
        by more than ``replan_tolerance`` (module docstring).
        """
        g = self.graph
        e = g.find_edge(a, b)
        added = e is None
        if e is None:
            e = g.add_edge(a, b, max(trav.time, 1e-9), trav.reward, 1.0)
        surprise = abs(g.reward[e] - trav.reward) > self.config.replan_tolerance
        g.set_experienced(e, trav.reward, max(trav.time, 1e-9), self.config.experience_update)
        if self.config.use_prediction:
            propagate_experience(g, e, self.config.prediction)
        self._dirty = self._dirty or surprise or added

    def _take_edge(
        self, i: int, e: int, x: FloatArray, max_steps: int
    ) -> tuple[int, FloatArray, Traversal]:
        g = self.graph
        j = int(g.dst[e])
        plan = self.controller.plan(x, g.states[j])
        if plan is None:
            g.delete_edge(e)
            self._dirty = True
            return i, x, Traversal(x, 0.0, 0.0, False)
        trav = self._interact(x, plan.controls[:max_steps])
        if trav.terminated:
            self._record(i, GOAL, trav)
            return GOAL, trav.final_state, trav
        if g.distance(trav.final_state, g.states[j]) <= self.config.arrival_tolerance:
            self._record(i, j, trav)
            return j, trav.final_state, trav
        if plan.n_steps > max_steps:  # cut by the horizon: no verdict on the edge
            return i, trav.final_state, trav
        g.delete_edge(e)  # the local controller could not complete the connection
        self._dirty = True
        k = self._arrive(trav.final_state)
        if k != i:
            self._record(i, k, trav)
        return k, trav.final_state, trav

    def _take_exit(
        self, c: int, x: FloatArray, max_steps: int
    ) -> tuple[int, FloatArray, Traversal]:
        cand = self.queue.pop(int(self._exits[c]))
        self._dirty = True
        trav = self._interact(x, cand.controls[:max_steps])
        if trav.terminated:
            self._record(cand.parent, GOAL, trav)
            return GOAL, trav.final_state, trav
        k = self._arrive(trav.final_state)
        if k != cand.parent:
            self._record(cand.parent, k, trav)
        self._visit(k)
        return k, trav.final_state, trav

    def _choose(self, i: int, greedy: bool) -> int:
        vals = self.plan()
        if greedy:
            assert self._real is not None
            return int(self._real.action[i])
        if self.phase != "explore" and self.rng.random() < self.config.epsilon:
            out = self.graph.out_edges(i)
            if out and self.config.confidence_exploration:
                e = np.asarray(out, dtype=np.int64)
                p = confidence_probabilities(self.graph.weight[e], self.graph.visited[e])
                return int(e[self.rng.choice(e.size, p=p)])
            if out:
                return int(out[self.rng.integers(len(out))])
        return int(vals.action[i])

    def run_episode(self, greedy: bool = False) -> Episode:
        """One episode from ``x^S``, bounded by the task's horizon and ``max_episode_edges``.

        Parameters
        ----------
        greedy : bool
            Follow the greedy policy on the real edges (no exploration edges, no epsilon); where
            no action has a finite value the agent holds still (zero control) to the horizon.
        """
        node, x = START, self.start.copy()
        total, t0, reached = 0.0, self.training_time, False
        steps_left = self.task.horizon
        for _ in range(self.config.max_episode_edges):
            if steps_left <= 0:
                break
            a = self._choose(node, greedy)
            if a == -1:
                if greedy:
                    trav = self._interact(x, np.zeros((steps_left, self.task.n_u)))
                    total += trav.reward
                    reached = trav.terminated
                    self.goal_reached = self.goal_reached or reached
                break
            if a >= 0:
                node, x, trav = self._take_edge(node, a, x, steps_left)
                self._visit(node)  # e.g. a node where a blocked traversal stopped
            else:
                node, x, trav = self._take_exit(-2 - a, x, steps_left)
            total += trav.reward
            steps_left -= max(1, round(trav.time / self.task.dt))
            if node == GOAL:
                reached = self.goal_reached = True
                break
        ep = Episode(total, self.training_time - t0, reached, self.training_time)
        self.episodes.append(ep)
        return ep

    # -- phases ------------------------------------------------------------------------------
    def _update_phase(self) -> None:
        if self.phase == "refine" and not np.isfinite(self.best_path_value):
            # failed traversals deleted the last path to the goal: explore again
            self.phase, self._dirty = "explore", True
            return
        if self.phase != "explore":
            return
        best = self.best_path_value
        forward = self._solve(reverse=True).values
        reachable, scores = self.queue.best(forward, 1)
        if self.goal_reached and np.isfinite(best):
            # refinement once the goal was actually reached (Sec. 3.2.2) and no candidate
            # scores above the best path (Sec. 3.3.1); a path of predicted edges is no solution
            if scores.size == 0 or scores[0] <= best:
                self.phase, self._dirty = "refine", True
                self.exploration_end = self.training_time
            return
        timed_out = self.training_time - self._level_since > self.config.resolution_time
        if reachable.size and not timed_out:
            return
        if self.level >= self.config.resolution_levels:
            if reachable.size or np.isfinite(best):
                return  # keep exploring (or trying predicted edges) at the finest resolution
            raise SolverError(
                f"goal unreachable: the exploration of {self.graph.n_nodes} nodes found no path "
                f"to the goal at the finest resolution (theta_min = {self.theta:g})"
            )
        self.level += 1
        self._level_since = self.training_time
        for i in sorted(self.visited_nodes):
            self._candidates_of(i)

    def refine(self) -> int:
        """Insert up to ``nodes_per_refinement`` successors of selected nodes (Sec. 3.3.2).

        Returns
        -------
        int
            Number of inserted nodes.
        """
        g, cfg, task = self.graph, self.config, self.task
        self.plan()
        assert self._real is not None
        score = self._solve(reverse=True).values + self._real.values
        p = selection_probabilities(score, g.out_degree(), cfg.selection_temperature)
        if not np.any(p > 0):
            return 0
        lo, hi = task.control_bounds
        s_lo, s_hi = task.state_bounds
        added = 0
        for _ in range(cfg.nodes_per_refinement):
            i = int(self.rng.choice(p.size, p=p))
            e = int(self._real.action[i])
            if e < 0:
                continue
            plan = self.controller.plan(g.states[i], g.states[int(g.dst[e])])
            if plan is None:
                continue
            law = vary_control_law(self.rng, plan.controls, cfg.control_variation,
                                   cfg.time_variation, lo, hi, 4 * plan.n_steps)
            x = simulate_model(task, g.states[i], law)
            if (np.any(x < s_lo) or np.any(x > s_hi) or task.terminated(x)
                    or g.nearest(x)[1] < cfg.refine_theta):
                continue
            self._add_node(x)
            added += 1
        return added

    def train(self, until_time: float, max_episodes: int = 100_000) -> list[Episode]:
        """Train until ``until_time`` seconds of interaction (or ``max_episodes`` episodes).

        Can be called repeatedly with growing ``until_time``.

        Raises
        ------
        SolverError
            If the goal is unreachable (the exploration ends without a path at the finest
            resolution).
        """
        new: list[Episode] = []
        stalled = 0
        for _ in range(max_episodes):
            if self.training_time >= until_time:
                break
            before = self.training_time
            new.append(self.run_episode())
            self._update_phase()
            if self.phase == "refine" and len(self.episodes) % self.config.refine_every == 0:
                self.refine()
            stalled = stalled + 1 if self.training_time == before else 0
            if stalled > self.config.resolution_levels + 2:
                raise SolverError(
                    f"no progress: {stalled} episodes without any action from the start "
                    f"(graph of {self.graph.n_nodes} nodes, phase {self.phase!r})"
                )
        return new

    def greedy_path(self) -> list[int]:
        """Nodes of the greedy path on the real edges from ``x^S`` (``config.greedy_edges``).

        The path ends at ``x^G`` or at a node without a finite value (at most ``n_nodes`` edges).
        """
        if self.config.greedy_edges == "experienced":
            return self._greedy_copy().greedy_path_on_live_edges()
        return self.greedy_path_on_live_edges()

    def greedy_path_on_live_edges(self) -> list[int]:
        """:meth:`greedy_path` on all live edges (unvisited ones at their prediction)."""
        self.plan()
        assert self._real is not None
        path, node = [START], START
        for _ in range(self.graph.n_nodes):
            e = int(self._real.action[node])
            if e < 0:
                break
            node = int(self.graph.dst[e])
            path.append(node)
            if node == GOAL:
                break
        return path

    def _greedy_copy(self) -> GraphAgent:
        """A copy for greedy evaluation (visited edges only if ``greedy_edges`` says so)."""
        agent = copy.deepcopy(self)
        if self.config.greedy_edges == "experienced":
            g = agent.graph
            live = g.live_edges()
            for e in live[~g.visited[live]]:
                g.delete_edge(int(e))
            agent._dirty = True
        return agent

    # -- evaluation --------------------------------------------------------------------------
    def evaluate(self) -> tuple[float, bool]:
        """Return of the greedy policy and whether it reaches the goal (learner unchanged).

        A greedy episode (:meth:`run_episode` with ``greedy=True``) on a copy of the agent: the
        policy re-plans after a failed edge as the agent would, but neither the graph nor the
        training time of this agent change. With ``config.greedy_edges="experienced"`` the
        copy's graph keeps only the visited edges.
        """
        ep = self._greedy_copy().run_episode(greedy=True)
        return ep.reward, ep.reached_goal
