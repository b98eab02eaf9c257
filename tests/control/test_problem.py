"""OptimalControlProblem: validation at construction and the stored (normalized) bounds."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control import OptimalControlProblem
from ocskills.control.dynamics.linear_dynamics import random_lq_problem
from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError


def test_problem_normalizes_bounds_and_copies_x0() -> None:
    dyn, cost, x0 = random_lq_problem(0)
    problem = OptimalControlProblem(dyn, cost, x0, u_bounds=(-1.0, [2.0, 3.0]),
                                    x_bounds=(None, 5.0))
    x0[0] += 1.0  # the problem holds its own copy
    assert problem.x0[0] == x0[0] - 1.0
    assert problem.horizon == problem.T == cost.horizon
    np.testing.assert_array_equal(problem.u_low, [-1.0, -1.0])
    np.testing.assert_array_equal(problem.u_high, [2.0, 3.0])
    np.testing.assert_array_equal(problem.x_low, np.full(4, -np.inf))
    np.testing.assert_array_equal(problem.x_high, np.full(4, 5.0))
    assert problem.has_control_bounds and problem.has_state_bounds
    free = OptimalControlProblem(dyn, cost, problem.x0)
    assert not free.has_control_bounds and not free.has_state_bounds


def test_problem_validation_errors() -> None:
    dyn, cost, x0 = random_lq_problem(0)
    with pytest.raises(ShapeError, match="x0"):
        OptimalControlProblem(dyn, cost, np.zeros(3))
    with pytest.raises(NonFiniteError, match="x0"):
        OptimalControlProblem(dyn, cost, np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(BoundsError, match="control bounds"):
        OptimalControlProblem(dyn, cost, x0, u_bounds=([1.0, 0.0], [0.0, 1.0]))
    with pytest.raises(BoundsError, match="state bounds"):
        OptimalControlProblem(dyn, cost, x0, x_bounds=(np.nan, 1.0))
    with pytest.raises(ShapeError, match="control bounds upper"):
        OptimalControlProblem(dyn, cost, x0, u_bounds=(-1.0, [1.0, 1.0, 1.0]))
    with pytest.raises(ShapeError, match="pair"):
        OptimalControlProblem(dyn, cost, x0, u_bounds=-1.0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="differs from the cost's horizon 20"):
        OptimalControlProblem(dyn, cost, x0, horizon=19)
    with pytest.raises(ConfigError, match="positive integer"):
        OptimalControlProblem(dyn, cost, x0, horizon=True)


# Written against the surviving mutants of the `control/problem.py` mutation run
# (docs/mutation/control_ilqg_driver.md): full messages, both sides of each boundary.


def test_problem_messages_in_full() -> None:
    dyn, cost, x0 = random_lq_problem(0)
    with pytest.raises(ShapeError, match=r"^x0 must have shape \(4,\), got shape \(3,\)$"):
        OptimalControlProblem(dyn, cost, np.zeros(3))
    with pytest.raises(ShapeError, match=r"^control bounds \(a pair \(lower, upper\)\) must "
                                         r"have shape \(2,\), got shape \(\)$"):
        OptimalControlProblem(dyn, cost, x0, u_bounds=-1.0)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^state bounds \(a pair \(lower, upper\)\) must "
                                         r"have shape \(2,\), got shape \(3,\)$"):
        OptimalControlProblem(dyn, cost, x0, x_bounds=(0.0, 1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^control bounds lower bound must have shape \(2,\), "
                                         r"got shape \(3,\)$"):
        OptimalControlProblem(dyn, cost, x0, u_bounds=(np.zeros(3), None))
    with pytest.raises(ShapeError, match=r"^state bounds upper bound must have shape \(4,\), "
                                         r"got shape \(1, 4\)$"):
        OptimalControlProblem(dyn, cost, x0, x_bounds=(None, np.ones((1, 4))))
    with pytest.raises(BoundsError, match=r"^control bounds: lower bound 1 > upper bound 0 at "
                                          r"index 0; each lower bound must not exceed its "
                                          r"upper bound$"):
        OptimalControlProblem(dyn, cost, x0, u_bounds=([1.0, 0.0], [0.0, 1.0]))
    with pytest.raises(BoundsError, match=r"^state bounds bounds must not be NaN$"):
        OptimalControlProblem(dyn, cost, x0, x_bounds=(np.nan, 1.0))
    with pytest.raises(ConfigError, match=r"^horizon 19 differs from the cost's horizon 20; "
                                          r"build the cost for the problem's horizon$"):
        OptimalControlProblem(dyn, cost, x0, horizon=19)
    for bad in (True, 0, -1, 20.0, "20"):
        with pytest.raises(ConfigError,
                           match=rf"^horizon must be a positive integer, got {bad!r}$"):
            OptimalControlProblem(dyn, cost, x0, horizon=bad)  # type: ignore[arg-type]


def test_problem_horizon_one_and_numpy_integers() -> None:
    dyn, cost, x0 = random_lq_problem(1, T=1)
    problem = OptimalControlProblem(dyn, cost, x0, horizon=np.int64(1))  # type: ignore[arg-type]
    assert problem.horizon == problem.T == 1 and type(problem.horizon) is int
    dyn, cost, x0 = random_lq_problem(1)
    assert OptimalControlProblem(dyn, cost, x0, horizon=20).horizon == 20


def test_problem_bounds_one_side_lists_and_copies() -> None:
    dyn, cost, x0 = random_lq_problem(0)
    lo = np.array([-1.0, -2.0])
    only_lower = OptimalControlProblem(dyn, cost, x0, u_bounds=[lo, None],  # type: ignore[arg-type]
                                       x_bounds=(np.full(4, -3.0), None))
    lo[0] = 5.0  # the problem holds its own copy of each bound
    np.testing.assert_array_equal(only_lower.u_low, [-1.0, -2.0])
    np.testing.assert_array_equal(only_lower.u_high, [np.inf, np.inf])
    assert only_lower.u_low.dtype == np.float64
    assert only_lower.has_control_bounds and only_lower.has_state_bounds
    only_upper = OptimalControlProblem(dyn, cost, x0, u_bounds=(None, 0.5),
                                       x_bounds=[None, np.array([1, 2, 3, 4])])  # type: ignore[arg-type]
    np.testing.assert_array_equal(only_upper.u_low, [-np.inf, -np.inf])
    np.testing.assert_array_equal(only_upper.u_high, [0.5, 0.5])
    np.testing.assert_array_equal(only_upper.x_high, [1.0, 2.0, 3.0, 4.0])
    assert only_upper.x_high.dtype == np.float64
    assert only_upper.has_control_bounds and only_upper.has_state_bounds
    none = OptimalControlProblem(dyn, cost, x0, u_bounds=None,  # type: ignore[arg-type]
                                 x_bounds=(-np.inf, np.inf))
    assert not none.has_control_bounds and not none.has_state_bounds
    assert (none.n_x, none.n_u) == (4, 2)
