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
