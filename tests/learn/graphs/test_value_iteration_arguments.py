"""Value iteration (Sec. 3.2.1): the sweep count of Bellman-Ford, the default sweep bound, the
greedy actions at terminal and value-less nodes, and every argument check in full."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.learn.graphs import value_iteration


def chain(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges i -> i - 1 (reward -1) of a chain whose node 0 is the goal (value 0)."""
    src = np.arange(1, n)
    tv = np.full(n, np.nan)
    tv[0] = 0.0
    return src, src - 1, tv


@pytest.mark.parametrize("tol", [1e-10, 0.0])
def test_a_chain_needs_one_sweep_per_node(tol: float) -> None:
    """Node i gets its value -i in sweep i; the sweep after the last change ends it: n sweeps
    for n nodes, exact values (also with tol = 0), within the bound n (not n - 1)."""
    n = 6
    src, dst, tv = chain(n)
    res = value_iteration(n, src, dst, -np.ones(n - 1), np.ones(n - 1), tv, tol=tol)
    np.testing.assert_array_equal(res.values, -np.arange(n, dtype=float))
    assert res.iterations == n
    np.testing.assert_array_equal(res.action, [-1, 0, 1, 2, 3, 4])
    assert value_iteration(n, src, dst, -np.ones(n - 1), np.ones(n - 1), tv,
                           max_iterations=n).iterations == n
    with pytest.raises(SolverError, match=r"^value iteration did not converge in 5 sweeps over "
                                          r"6 nodes \(a cycle of positive reward without "
                                          r"discounting\?\); use gamma < 1$"):
        value_iteration(n, src, dst, -np.ones(n - 1), np.ones(n - 1), tv, max_iterations=n - 1)


def test_default_sweep_bounds() -> None:
    """Undiscounted: n + 2 sweeps (5 for 3 nodes); discounted (gamma = 0.5): n + 2 +
    ceil(log(tol / D) / log(gamma)) = 41 with D = 2 (0 + 1 / 0.5) = 4, enough for the geometric
    convergence of a positive cycle (V1 = 2, tolerance of the stop); no edges: the terminal
    values in one sweep."""
    src, dst = np.array([1, 2, 1]), np.array([2, 1, 0])
    tv = np.array([0.0, np.nan, np.nan])
    r = np.array([1.0, 1.0, -1.0])
    with pytest.raises(SolverError, match=r"^value iteration did not converge in 5 sweeps "
                                          r"over 3 nodes"):
        value_iteration(3, src, dst, r, np.ones(3), tv)
    res = value_iteration(3, src, dst, r, np.full(3, 0.5), tv)
    assert res.values[1] == pytest.approx(2.0, abs=1e-8)
    assert 30 < res.iterations <= 3 + 2 + 34
    empty = np.zeros(0, dtype=np.int64)
    alone = value_iteration(2, empty, empty, np.zeros(0), np.zeros(0), np.array([1.0, np.nan]))
    np.testing.assert_array_equal(alone.values, [1.0, -np.inf])
    assert alone.iterations == 1
    np.testing.assert_array_equal(alone.action, [-1, -1])


def test_no_action_at_terminal_nodes_or_without_a_value() -> None:
    """The goal 0 has an outgoing edge (ignored: terminal), node 2 leads only to the dead end 3
    (value -inf): their actions are -1; an edge from node 0 is valid."""
    src, dst = np.array([0, 1, 2]), np.array([1, 0, 3])
    tv = np.array([1.0, np.nan, np.nan, np.nan])
    res = value_iteration(4, src, dst, np.array([5.0, -1.0, -1.0]), np.ones(3), tv)
    np.testing.assert_array_equal(res.values, [1.0, 0.0, -np.inf, -np.inf])
    np.testing.assert_array_equal(res.action, [-1, 1, -1, -1])


def test_argument_messages_in_full() -> None:
    tv = np.array([0.0, np.nan])
    one, zero = np.ones(1), np.zeros(1)
    with pytest.raises(ConfigError, match=r"^src, dst, reward and discount need one entry per "
                                          r"edge; terminal_value one per node$"):
        value_iteration(2, np.array([1]), np.array([0]), zero, one, np.zeros(3))
    nodes = r"^edge end points must be node indices 0\.\.1$"
    for s, d in ((-1, 0), (2, 0), (1, -1), (1, 2)):
        with pytest.raises(ConfigError, match=nodes):
            value_iteration(2, np.array([s]), np.array([d]), zero, one, tv)
    bad = r"^rewards must not be NaN and discounts must lie in \(0, 1\]$"
    for reward, discount in ((np.nan, 1.0), (0.0, 1.5), (0.0, 0.0)):
        with pytest.raises(ConfigError, match=bad):
            value_iteration(2, np.array([1]), np.array([0]), np.array([reward]),
                            np.array([discount]), tv)
    with pytest.raises(ConfigError, match=r"^exit_src and exit_value need one entry per "
                                          r"exploration edge$"):
        value_iteration(2, np.array([1]), np.array([0]), zero, one, tv,
                        exit_src=np.array([1, 1]), exit_value=np.array([0.5]))


@pytest.mark.parametrize("exit_reward", [-95.0, -1e6])
def test_default_sweep_bound_scales_with_the_values(exit_reward: float) -> None:
    """A discounted positive cycle whose value starts far from its fixed point: V1 climbs from
    the exit's ``exit_reward`` to 2 (gamma = 0.5), which takes 43 sweeps for -95 and 56 for -1e6
    (counted with a bound of 500), more than the scale-free bound n + 2 + ceil(log(tol) /
    log(gamma)) = 39 that made the default raise "a cycle of positive reward without
    discounting?". The default bound (with D = 2 |exit_reward| / (1 - gamma)) converges to the
    same values and sweep count, exactly (the same iterates)."""
    src, dst = np.array([1, 2, 1]), np.array([2, 1, 0])
    tv = np.array([0.0, np.nan, np.nan])
    r = np.array([1.0, 1.0, exit_reward])
    wide = value_iteration(3, src, dst, r, np.full(3, 0.5), tv, max_iterations=500)
    assert wide.iterations > 39
    res = value_iteration(3, src, dst, r, np.full(3, 0.5), tv)
    np.testing.assert_array_equal(res.values, wide.values)
    assert res.iterations == wide.iterations
    assert res.values[1] == pytest.approx(2.0, abs=1e-8)
