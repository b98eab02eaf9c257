r"""Prioritized sweeping on grids (Moore & Atkeson, 1993), the baseline of thesis Sec. 3.5.

The continuous state is discretized by a grid (:class:`Grid`); the agent learns from experience
a tabular model, the counts ``N(s, a, s')``, the mean reward ``R_hat(s, a)`` and the transition
probabilities ``P_hat(s' | s, a) = N(s, a, s') / N(s, a)``, and backs values up with

.. math:: Q(s, a) = \hat R(s, a) + \gamma \sum_{s'} \hat P(s' | s, a) V(s'), \qquad
          V(s) = \max_a Q(s, a)

(terminal successors have ``V = 0``; untried actions keep an optimistic value). After each
observed transition the state's backup runs first; a value change ``Delta`` of ``s`` gives each
predecessor ``(p, a)`` the priority ``P_hat(s | p, a) |Delta|``; a sweep backs up at most
``n_backups`` states of the highest priority above ``theta``.
"""

from __future__ import annotations

import heapq
import itertools
import math
from abc import ABC, abstractmethod
from collections import defaultdict
from collections.abc import Callable

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray
from ocskills.learn.graphs.environment import Traversal, execute_controls
from ocskills.tasks.base import EpisodicTask


class Grid:
    """A regular grid over the box ``[lower, upper]`` with ``shape[d]`` cells along axis ``d``.

    Raises
    ------
    ConfigError
        For a grid with a zero-size axis or an empty box.
    """

    def __init__(self, lower: FloatArray, upper: FloatArray, shape: tuple[int, ...]) -> None:
        lo, hi = check_bounds("grid", lower, upper)
        if len(shape) != lo.size or any(int(n) < 1 for n in shape):
            raise ConfigError(f"grid shape must have {lo.size} entries >= 1, got {shape}")
        if np.any(~np.isfinite(lo)) or np.any(~np.isfinite(hi)) or np.any(hi <= lo):
            raise ConfigError(f"grid box must be finite and non-empty, got [{lo}, {hi}]")
        self.lower, self.upper = lo, hi
        self.shape = tuple(int(n) for n in shape)

    @property
    def n_cells(self) -> int:
        """Number of cells."""
        return math.prod(self.shape)

    def index(self, x: FloatArray) -> int:
        """Flat index of the cell containing ``x`` (clipped into the box)."""
        xv = check_array("state", x, (self.lower.size,))
        n = np.asarray(self.shape)
        k = np.floor((xv - self.lower) / (self.upper - self.lower) * n).astype(np.int64)
        return int(np.ravel_multi_index(tuple(np.clip(k, 0, n - 1)), self.shape))


def grid_actions(lower: FloatArray, upper: FloatArray, levels: int = 3) -> FloatArray:
    """All controls with each entry on ``levels`` equally spaced values, except the center.

    For a 2-D velocity box with ``levels = 3`` these are the 8 compass moves at full speed on
    each axis; shape (levels^n_u - 1, n_u) for odd ``levels``.
    """
    lo, hi = check_bounds("control", lower, upper)
    if levels < 2:
        raise ConfigError(f"levels must be >= 2, got {levels}")
    axes = [np.linspace(a, b, levels) for a, b in zip(lo, hi, strict=True)]
    acts = np.array(list(itertools.product(*axes)))
    center = 0.5 * (lo + hi)
    return np.asarray(acts[np.any(np.abs(acts - center) > 1e-12, axis=1)])


class PrioritizedSweeping:
    """Tabular model learning with prioritized sweeping (module docstring).

    Parameters
    ----------
    n_states, n_actions : int
        Sizes of the tables (>= 1).
    gamma : float
        Discount per transition in ``(0, 1]``.
    optimistic_value : float
        ``Q`` of untried actions.
    n_backups : int
        Backups per sweep.
    theta : float
        Smallest priority queued.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        gamma: float = 0.99,
        optimistic_value: float = 0.0,
        n_backups: int = 50,
        theta: float = 1e-6,
    ) -> None:
        if n_states < 1 or n_actions < 1 or n_backups < 1:
            raise ConfigError("n_states, n_actions and n_backups must be >= 1")
        if not 0 < gamma <= 1 or not theta > 0:
            raise ConfigError(f"need gamma in (0, 1] and theta > 0, got {gamma}, {theta}")
        self.n_states, self.n_actions = int(n_states), int(n_actions)
        self.gamma, self.optimistic_value = float(gamma), float(optimistic_value)
        self.n_backups, self.theta = int(n_backups), float(theta)
        self.counts = np.zeros((n_states, n_actions))
        self.reward_sum = np.zeros((n_states, n_actions))
        self.next_counts: dict[tuple[int, int], dict[int, float]] = defaultdict(dict)
        self.terminal_counts = np.zeros((n_states, n_actions))
        self.preds: dict[int, set[tuple[int, int]]] = defaultdict(set)
        self.values = np.full(n_states, self.optimistic_value)
        self._heap: list[tuple[float, int]] = []

    def q_values(self, s: int) -> FloatArray:
        """``Q(s, .)`` from the model (n_actions,)."""
        q = np.full(self.n_actions, self.optimistic_value)
        for a in np.flatnonzero(self.counts[s] > 0):
            n = self.counts[s, a]
            future = sum(c * self.values[s2] for s2, c in self.next_counts[(s, int(a))].items())
            q[a] = self.reward_sum[s, a] / n + self.gamma * future / n
        return q

    def _backup(self, s: int) -> None:
        new = float(np.max(self.q_values(s)))
        delta = abs(new - self.values[s])
        self.values[s] = new
        if delta <= 0:
            return
        for p, a in self.preds[s]:
            prio = self.next_counts[(p, a)][s] / self.counts[p, a] * delta
            if prio > self.theta:
                heapq.heappush(self._heap, (-prio, p))

    def observe(self, s: int, a: int, reward: float, s_next: int | None) -> None:
        """Record ``s --a--> s_next`` (``None``: terminal) with ``reward``, back up ``s``, sweep."""
        if not (0 <= s < self.n_states and 0 <= a < self.n_actions):
            raise ConfigError(f"state {s} or action {a} outside the tables")
        self.counts[s, a] += 1
        self.reward_sum[s, a] += reward
        if s_next is None:
            self.terminal_counts[s, a] += 1
        else:
            nxt = self.next_counts[(s, a)]
            nxt[s_next] = nxt.get(s_next, 0.0) + 1.0
            self.preds[s_next].add((s, a))
        self._backup(s)
        self.sweep()

    def sweep(self, n_backups: int | None = None) -> int:
        """Back up up to ``n_backups`` queued states by priority; returns the number done."""
        done = 0
        for _ in range(self.n_backups if n_backups is None else n_backups):
            if not self._heap:
                break
            _, s = heapq.heappop(self._heap)
            self._backup(s)
            done += 1
        return done

    def greedy(self, s: int, rng: np.random.Generator) -> int:
        """A greedy action of ``s`` (ties broken at random)."""
        q = self.q_values(s)
        best = np.flatnonzero(q >= q.max() - 1e-12)
        return int(rng.choice(best))


def held_action_episode(
    task: EpisodicTask,
    x0: FloatArray,
    actions: FloatArray,
    action_steps: int,
    choose: Callable[[FloatArray], int],
    observe: Callable[[FloatArray, int, Traversal], None] | None = None,
) -> tuple[float, bool]:
    """One episode of discrete actions, each held for ``action_steps`` steps, to the horizon.

    ``choose(x)`` picks the action index; ``observe(x, a, traversal)`` (if given) sees every
    executed action. Returns the episode's reward and whether the task terminated.
    """
    x, total, steps = x0, 0.0, 0
    while steps < task.horizon:
        a = choose(x)
        n = min(action_steps, task.horizon - steps)
        trav = execute_controls(task, x, np.tile(actions[a], (n, 1)))
        steps += max(1, round(trav.time / task.dt))
        total += trav.reward
        if observe is not None:
            observe(x, a, trav)
        x = trav.final_state
        if trav.terminated:
            return total, True
    return total, False


class HeldActionAgent(ABC):
    """Base of the baseline agents: epsilon-greedy discrete held actions on a task.

    Subclasses give the greedy action (:meth:`greedy_action`) and learn from each executed
    action (:meth:`learn_from`); the episode loop, training and evaluation are here.

    Parameters
    ----------
    task : EpisodicTask
        The environment (rewards are negative costs).
    actions : ndarray, shape (n_actions, n_u)
        Discrete controls, each held for ``action_steps`` control steps.
    action_steps : int
        Steps per action.
    epsilon : float
        Exploration rate.
    rng : seed or Generator
        Randomness of the exploration and of ties.
    """

    def __init__(
        self, task: EpisodicTask, actions: FloatArray, action_steps: int, epsilon: float,
        rng: SeedLike,
    ) -> None:
        self.task = task
        self.actions = check_array("actions", actions, (None, task.n_u))
        if self.actions.shape[0] < 1 or action_steps < 1 or not 0 <= epsilon <= 1:
            raise ConfigError("need >= 1 action, action_steps >= 1 and epsilon in [0, 1]")
        self.action_steps, self.epsilon = int(action_steps), float(epsilon)
        self.rng = make_rng(rng)
        self.training_time = 0.0

    @abstractmethod
    def greedy_action(self, x: FloatArray) -> int:
        """The greedy action index in state ``x``."""

    @abstractmethod
    def learn_from(self, x: FloatArray, a: int, trav: Traversal) -> None:
        """Update from action ``a`` executed in ``x`` with the experience ``trav``."""

    def _choose(self, x: FloatArray, learn: bool) -> int:
        if learn and self.rng.random() < self.epsilon:
            return int(self.rng.integers(self.actions.shape[0]))
        return self.greedy_action(x)

    def _observe(self, x: FloatArray, a: int, trav: Traversal) -> None:
        self.training_time += trav.time
        self.learn_from(x, a, trav)

    def run_episode(self, learn: bool = True) -> tuple[float, bool]:
        """One episode from the task's start; returns its reward and whether it terminated."""
        return held_action_episode(
            self.task, self.task.initial_state(self.rng), self.actions, self.action_steps,
            lambda x: self._choose(x, learn), self._observe if learn else None,
        )

    def train(self, until_time: float, max_episodes: int = 100_000) -> None:
        """Episodes until ``until_time`` seconds of interaction (or ``max_episodes``)."""
        for _ in range(max_episodes):
            if self.training_time >= until_time:
                break
            self.run_episode()

    def evaluate(self) -> tuple[float, bool]:
        """Return of the greedy policy (no learning, no training time)."""
        return self.run_episode(learn=False)


class GridAgent(HeldActionAgent):
    """Prioritized sweeping on a task, through a grid and discrete held actions.

    Parameters
    ----------
    task : EpisodicTask
        The environment (rewards are negative costs).
    grid : Grid
        Discretization of the state.
    actions : ndarray, shape (n_actions, n_u)
        Discrete controls, each held for ``action_steps`` control steps.
    action_steps : int
        Steps per action.
    epsilon : float
        Exploration rate (besides the optimistic initial values).
    rng : seed or Generator
        Randomness of the exploration.
    gamma, optimistic_value, n_backups, theta
        Options of :class:`PrioritizedSweeping`.
    """

    def __init__(
        self,
        task: EpisodicTask,
        grid: Grid,
        actions: FloatArray,
        action_steps: int = 1,
        epsilon: float = 0.05,
        rng: SeedLike = None,
        gamma: float = 0.99,
        optimistic_value: float = 0.0,
        n_backups: int = 50,
        theta: float = 1e-6,
    ) -> None:
        super().__init__(task, actions, action_steps, epsilon, rng)
        self.grid = grid
        self.ps = PrioritizedSweeping(grid.n_cells, self.actions.shape[0], gamma,
                                      optimistic_value, n_backups, theta)

    def greedy_action(self, x: FloatArray) -> int:
        """Greedy action of the cell of ``x``."""
        return self.ps.greedy(self.grid.index(x), self.rng)

    def learn_from(self, x: FloatArray, a: int, trav: Traversal) -> None:
        """Model update and prioritized sweep."""
        nxt = None if trav.terminated else self.grid.index(trav.final_state)
        self.ps.observe(self.grid.index(x), a, trav.reward, nxt)
