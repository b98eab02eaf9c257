"""The FQI history ``H = {(s_i, a_i, r_i, s'_i, d_i)}`` (ch. 4.2, ch. 7): fields, dtypes, messages.

Every array is stored with the documented dtype (durations and options int64, terminals bool),
selections and concatenations keep the order exactly, and every message is checked in full.
Deterministic (fixed arrays, no random numbers); equalities are exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.value.history import History, Transitions, concatenate


def three() -> Transitions:
    """3 transitions, 2-D states, 1-D actions, options 0, 2, 0, durations 1, 4, 2."""
    s = np.arange(6, dtype=np.float64).reshape(3, 2)
    return Transitions(s, np.array([[0.5], [1.5], [2.5]]), np.array([-1.0, -2.0, -3.0]),
                       s + 10.0, np.array([1, 4, 2], dtype=np.int32), np.array([0, 1, 0]),
                       np.array([0, 2, 0], dtype=np.int32))


def test_fields_are_stored_with_their_dtypes() -> None:
    t = three()
    assert t.durations.dtype == np.int64 and t.options.dtype == np.int64
    assert t.terminals.dtype == np.bool_
    np.testing.assert_array_equal(t.terminals, [False, True, False])
    np.testing.assert_array_equal(t.durations, [1, 4, 2])
    assert (t.n, t.n_s, t.n_a) == (3, 2, 1)
    np.testing.assert_array_equal(t.state_actions, [[0, 1, 0.5], [2, 3, 1.5], [4, 5, 2.5]])
    np.testing.assert_array_equal(t.next_states, t.states + 10.0)


def test_select_of_option_and_concatenate_keep_the_order() -> None:
    t = three()
    picked = t.select(np.array([2, 0]))
    np.testing.assert_array_equal(picked.rewards, [-3.0, -1.0])
    np.testing.assert_array_equal(picked.durations, [2, 1])
    zero = t.of_option(0)
    np.testing.assert_array_equal(zero.states, t.states[[0, 2]])
    np.testing.assert_array_equal(zero.next_states, t.next_states[[0, 2]])
    np.testing.assert_array_equal(zero.actions, [[0.5], [2.5]])
    np.testing.assert_array_equal(zero.terminals, [False, False])
    np.testing.assert_array_equal(t.of_option(2).options, [2])
    assert t.of_option(1).n == 0
    both = concatenate(t, picked)
    np.testing.assert_array_equal(both.rewards, [-1.0, -2.0, -3.0, -3.0, -1.0])
    np.testing.assert_array_equal(both.options, [0, 2, 0, 0, 0])
    np.testing.assert_array_equal(both.terminals, [False, True, False, False, False])
    np.testing.assert_array_equal(both.actions[:, 0], [0.5, 1.5, 2.5, 2.5, 0.5])
    np.testing.assert_array_equal(both.next_states[3:], t.next_states[[2, 0]])
    np.testing.assert_array_equal(both.durations, [1, 4, 2, 2, 1])
    np.testing.assert_array_equal(concatenate(t).states, t.states)


def test_empty_and_flat_blocks() -> None:
    e = Transitions.empty(3, 2)
    assert e.states.shape == e.next_states.shape == (0, 3) and e.actions.shape == (0, 2)
    assert e.rewards.shape == e.durations.shape == e.terminals.shape == e.options.shape == (0,)
    # lists (integer rewards) on purpose: flat converts them to float64 arrays
    f = Transitions.flat([[1.0], [2.0]], [[0.0], [1.0]], [1, 2], [[2.0], [3.0]])  # type: ignore[arg-type]
    np.testing.assert_array_equal(f.durations, [1, 1])
    np.testing.assert_array_equal(f.options, [0, 0])
    np.testing.assert_array_equal(f.terminals, [False, False])
    assert f.rewards.dtype == np.float64 and f.states.dtype == np.float64
    g = Transitions.flat(f.states, f.actions, f.rewards, f.next_states,
                         terminals=[0, 1])  # type: ignore[arg-type]
    np.testing.assert_array_equal(g.terminals, [False, True])


def test_transition_messages_in_full() -> None:
    s, a, r = np.zeros((2, 2)), np.zeros((2, 1)), np.zeros(2)
    d, term, opt = np.ones(2, dtype=np.int64), np.zeros(2, dtype=bool), np.zeros(2, np.int64)
    Transitions(s, a, r, s, d, term, opt)  # valid: durations 1, options 0
    cases = [
        ((np.zeros(2), a, r, s, d, term, opt), ShapeError,
         r"^states must have shape \(any, any\), got shape \(2,\)$"),
        ((s, np.zeros((3, 1)), r, s, d, term, opt), ShapeError,
         r"^actions must have shape \(2, any\), got shape \(3, 1\)$"),
        ((s, a, np.zeros(3), s, d, term, opt), ShapeError,
         r"^rewards must have shape \(2,\), got shape \(3,\)$"),
        ((s, a, r, np.zeros((2, 3)), d, term, opt), ShapeError,
         r"^next_states must have shape \(2, 2\), got shape \(2, 3\)$"),
        ((s, a, r, s, np.ones(3, np.int64), term, opt), ShapeError,
         r"^durations must have shape \(2,\), got shape \(3,\)$"),
        ((s, a, r, s, np.array([1, 0]), term, opt), ConfigError,
         r"^durations must be integers >= 1 \(control steps per transition\)$"),
        ((s, a, r, s, np.array([1.0, 1.0]), term, opt), ConfigError,
         r"^durations must be integers >= 1 \(control steps per transition\)$"),
        ((s, a, r, s, d, np.zeros(3, bool), opt), ShapeError,
         r"^terminals must have shape \(2,\), got shape \(3,\)$"),
        ((s, a, r, s, d, term, np.zeros((2, 1), np.int64)), ShapeError,
         r"^options must have shape \(2,\), got shape \(2, 1\)$"),
        ((s, a, r, s, d, term, np.array([0, -1])), ConfigError,
         r"^options must be integers >= 0$"),
        ((s, a, r, s, d, term, np.array([0.0, 1.0])), ConfigError,
         r"^options must be integers >= 0$"),
    ]
    for args, error, message in cases:
        with pytest.raises(error, match=message):
            Transitions(*args)


def test_concatenate_and_history_messages_in_full() -> None:
    with pytest.raises(ShapeError, match=r"^states must have shape \(any, 2\), got shape "
                                         r"\(0, 3\)$"):
        concatenate(Transitions.empty(2, 1), Transitions.empty(3, 1))
    with pytest.raises(ShapeError, match=r"^actions must have shape \(any, 1\), got shape "
                                         r"\(0, 2\)$"):
        concatenate(Transitions.empty(2, 1), Transitions.empty(2, 1), Transitions.empty(2, 2))
    with pytest.raises(ConfigError, match=r"^concatenate needs at least one block of "
                                          r"transitions$"):
        concatenate()
    for n_s, n_a in ((0, 1), (1, 0)):
        with pytest.raises(ConfigError, match=rf"^history needs n_s >= 1 and n_a >= 1, got "
                                              rf"{n_s}, {n_a}$"):
            History(n_s, n_a)
    h = History(1, 1)  # the smallest dimensions are valid
    assert len(h) == 0 and h.data.n_s == 1 and h.data.n_a == 1
    with pytest.raises(ConfigError, match=r"^the history is empty: collect transitions before "
                                          r"fitting$"):
        h.require()
    with pytest.raises(ShapeError, match=r"^mask must have shape \(0,\), got shape \(1,\)$"):
        h.keep(np.ones(1, dtype=bool))


def test_history_keeps_by_a_mask_of_any_truthy_dtype() -> None:
    h = History(2, 1)
    h.add(three())
    assert h.require() is h.data and len(h) == 3
    h.keep(np.array([1, 0, 1]))  # integers read as booleans, not as indices
    np.testing.assert_array_equal(h.data.rewards, [-1.0, -3.0])
    np.testing.assert_array_equal(h.data.options, [0, 0])
