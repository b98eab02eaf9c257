r"""Batch data of fitted Q-iteration: the history ``H = {(s_i, a_i, r_i, s'_i, d_i)}``.

``d_i`` is the duration of transition ``i`` in control steps (1 for flat RL; a motion
template's length for an SMDP, ch. 7), ``terminal_i`` marks a transition into a terminal state
(no value after it) and ``option_i`` the option (motion template) that produced it (0 for flat
RL). :class:`Transitions` is one frozen block of data, :class:`History` the growing data set of
the data-collection / FQI cycles (ch. 4.2: "new episodes can be collected ... and the FQI
algorithm is restarted").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import BoolArray, FloatArray, IntArray


@dataclass(frozen=True)
class Transitions:
    """A block of ``N`` transitions (validated on construction).

    Attributes
    ----------
    states : ndarray, shape (N, n_s)
        ``s_i`` (observations as the learner sees them).
    actions : ndarray, shape (N, n_a)
        ``a_i`` as applied (after noise and clipping).
    rewards : ndarray, shape (N,)
        ``r_i`` (for an SMDP transition: the discounted reward summed over its ``d_i`` steps).
    next_states : ndarray, shape (N, n_s)
        ``s'_i``.
    durations : ndarray of int, shape (N,)
        ``d_i >= 1`` in control steps.
    terminals : ndarray of bool, shape (N,)
        ``s'_i`` is terminal.
    options : ndarray of int, shape (N,)
        Option index ``>= 0`` (0 for flat RL).

    Raises
    ------
    ShapeError
        Arrays of inconsistent lengths or dimensions.
    NonFiniteError
        NaN or infinite states, actions or rewards.
    ConfigError
        Durations below 1 or negative option indices.
    """

    states: FloatArray
    actions: FloatArray
    rewards: FloatArray
    next_states: FloatArray
    durations: IntArray
    terminals: BoolArray
    options: IntArray

    def __post_init__(self) -> None:
        s = check_array("states", self.states, (None, None))
        n, n_s = s.shape
        a = check_array("actions", self.actions, (n, None))
        r = check_array("rewards", self.rewards, (n,))
        s2 = check_array("next_states", self.next_states, (n, n_s))
        d = np.asarray(self.durations)
        if d.shape != (n,):
            raise ShapeError("durations", (n,), d.shape)
        if not np.issubdtype(d.dtype, np.integer) or np.any(d < 1):
            raise ConfigError("durations must be integers >= 1 (control steps per transition)")
        term = np.asarray(self.terminals)
        if term.shape != (n,):
            raise ShapeError("terminals", (n,), term.shape)
        opt = np.asarray(self.options)
        if opt.shape != (n,):
            raise ShapeError("options", (n,), opt.shape)
        if not np.issubdtype(opt.dtype, np.integer) or np.any(opt < 0):
            raise ConfigError("options must be integers >= 0")
        for name, value in (
            ("states", s), ("actions", a), ("rewards", r), ("next_states", s2),
            ("durations", d.astype(np.int64)), ("terminals", term.astype(bool)),
            ("options", opt.astype(np.int64)),
        ):
            object.__setattr__(self, name, value)

    @classmethod
    def empty(cls, n_s: int, n_a: int) -> Transitions:
        """No transitions, with state dimension ``n_s`` and action dimension ``n_a``."""
        return cls(
            np.zeros((0, n_s)), np.zeros((0, n_a)), np.zeros(0), np.zeros((0, n_s)),
            np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64),
        )

    @classmethod
    def flat(
        cls,
        states: FloatArray,
        actions: FloatArray,
        rewards: FloatArray,
        next_states: FloatArray,
        terminals: BoolArray | None = None,
    ) -> Transitions:
        """Flat-RL transitions: duration 1, option 0, non-terminal unless given."""
        n = int(np.shape(rewards)[0])
        term = np.zeros(n, dtype=bool) if terminals is None else np.asarray(terminals, bool)
        return cls(
            np.asarray(states, dtype=np.float64), np.asarray(actions, dtype=np.float64),
            np.asarray(rewards, dtype=np.float64), np.asarray(next_states, dtype=np.float64),
            np.ones(n, dtype=np.int64), term, np.zeros(n, dtype=np.int64),
        )

    @property
    def n(self) -> int:
        """Number of transitions ``N``."""
        return int(self.rewards.shape[0])

    @property
    def n_s(self) -> int:
        """State dimension."""
        return int(self.states.shape[1])

    @property
    def n_a(self) -> int:
        """Action dimension."""
        return int(self.actions.shape[1])

    @property
    def state_actions(self) -> FloatArray:
        """Regression inputs ``[s_i, a_i]``, shape (N, n_s + n_a)."""
        return np.hstack([self.states, self.actions])

    def select(self, mask: BoolArray | IntArray) -> Transitions:
        """The transitions picked by a boolean mask (N,) or an index array."""
        return Transitions(
            self.states[mask], self.actions[mask], self.rewards[mask], self.next_states[mask],
            self.durations[mask], self.terminals[mask], self.options[mask],
        )

    def of_option(self, option: int) -> Transitions:
        """The transitions of one option (a per-option data set, ch. 7)."""
        return self.select(self.options == option)


def concatenate(*blocks: Transitions) -> Transitions:
    """The blocks one after the other (same state and action dimensions; at least one).

    Raises
    ------
    ShapeError
        If the dimensions differ (e.g. a wrong action dimension).
    """
    if not blocks:
        raise ConfigError("concatenate needs at least one block of transitions")
    first = blocks[0]
    for b in blocks[1:]:
        if b.n_s != first.n_s:
            raise ShapeError("states", (None, first.n_s), b.states.shape)
        if b.n_a != first.n_a:
            raise ShapeError("actions", (None, first.n_a), b.actions.shape)
    return Transitions(
        np.vstack([b.states for b in blocks]),
        np.vstack([b.actions for b in blocks]),
        np.concatenate([b.rewards for b in blocks]),
        np.vstack([b.next_states for b in blocks]),
        np.concatenate([b.durations for b in blocks]),
        np.concatenate([b.terminals for b in blocks]),
        np.concatenate([b.options for b in blocks]),
    )


class History:
    """The growing data set ``H`` of an FQI learner (oldest transitions first).

    Parameters
    ----------
    n_s, n_a : int
        State and action dimensions.
    """

    def __init__(self, n_s: int, n_a: int) -> None:
        if n_s < 1 or n_a < 1:
            raise ConfigError(f"history needs n_s >= 1 and n_a >= 1, got {n_s}, {n_a}")
        self._data = Transitions.empty(n_s, n_a)

    @property
    def data(self) -> Transitions:
        """All transitions, oldest first."""
        return self._data

    def __len__(self) -> int:
        return self._data.n

    def add(self, transitions: Transitions) -> None:
        """Append a block of transitions (checked for dimensions)."""
        self._data = concatenate(self._data, transitions)

    def keep(self, mask: BoolArray) -> None:
        """Keep only the transitions where ``mask`` (N,) is true (local forgetting)."""
        m = np.asarray(mask, dtype=bool)
        if m.shape != (self._data.n,):
            raise ShapeError("mask", (self._data.n,), m.shape)
        self._data = self._data.select(m)

    def require(self) -> Transitions:
        """The data, or a clear error if there is none yet.

        Raises
        ------
        ConfigError
            If the history is empty.
        """
        if self._data.n == 0:
            raise ConfigError("the history is empty: collect transitions before fitting")
        return self._data
