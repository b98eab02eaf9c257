"""The torque-constrained inverse-dynamics QP's problem object and policy arguments (ch. 5).

Written against survivors of the mutation run of ``control/tracking/id_qp.py``
(``docs/mutation/control_tracking_local_validation.md``): messages in full, the policy passing
its ``S`` and ``W`` to the QP (an underactuated toy whose weighted least-squares torque is
known by hand, limits inactive, so the QP's optimum is that torque), ``last_solution``
before the first step. Deterministic; tolerances next to each check.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from exact_message import full

from ocskills.control.tracking.controllers import DesiredTrajectory
from ocskills.control.tracking.id_qp import (
    ConstrainedInverseDynamicsPolicy,
    build_id_qp,
    solve_id_qp,
)
from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.core.types import FloatArray

M_TOY = np.array([[2.0, 0.5], [0.5, 1.0]])


class _Toy:
    """Two joints, the first actuated (``S = e_0``), constant ``M``, zero bias."""

    actuation_matrix: Any = np.array([[1.0], [0.0]])

    def mass_matrix(self, q: Any) -> FloatArray:
        return M_TOY

    def bias(self, q: Any, qd: Any) -> FloatArray:
        return np.zeros(2)



def test_accelerations_check_the_control_shape() -> None:
    problem = build_id_qp(np.eye(2), np.zeros(2), np.zeros(2), None, -1.0, 1.0)
    np.testing.assert_array_equal(problem.accelerations([1.0, -0.5]), [1.0, -0.5])  # M = I
    with pytest.raises(ShapeError, match=full("u must have shape (2,), got shape (3,)")):
        problem.accelerations(np.zeros(3))


def test_unknown_solver_is_named() -> None:
    problem = build_id_qp(np.eye(2), np.zeros(2), np.zeros(2), None, -1.0, 1.0)
    message = "unknown QP solver 'nope'; valid QP solver names: osqp"
    with pytest.raises(UnknownNameError, match=full(message)):
        solve_id_qp(problem, "nope")
    traj = DesiredTrajectory(np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(UnknownNameError, match=full(message)):
        ConstrainedInverseDynamicsPolicy(_Toy(), traj, 1.0, 1.0, -1.0, 1.0, solver="nope")


def test_policy_passes_its_actuation_and_weight() -> None:
    """``u = a^T W c / (a^T W a)`` with ``a = M^-1 e_0``, ``c = z`` (zero bias): the scalar
    normal equation by hand (1e-7: OSQP then the active-set refinement); the weight moves
    it by more than 0.1; limits [-10, 10] inactive."""
    y = np.array([[1.0, 0.5], [1.0, 0.5]])
    traj = DesiredTrajectory(y, np.zeros((2, 2)), np.zeros((2, 2)))
    x = np.zeros(4)
    z = 2.0 * y[0]
    a = np.linalg.solve(M_TOY, [1.0, 0.0])
    W = np.diag([3.0, 5.0])
    pol = ConstrainedInverseDynamicsPolicy(_Toy(), traj, 2.0, 1.0, -10.0, 10.0,
                                           weight=[3.0, 5.0])
    assert pol.last_solution is None
    u = pol.act(x, 0)
    assert u.shape == (1,)
    assert u[0] == pytest.approx(float(a @ W @ z / (a @ W @ a)), abs=1e-7)
    assert abs(u[0] - float(a @ z / (a @ a))) > 0.1
    assert pol.last_solution is not None
    np.testing.assert_array_equal(pol.last_solution.problem.weight, W)
    np.testing.assert_array_equal(pol.problem(x, 0).weight, W)


def test_solution_records_its_solver_and_problem() -> None:
    """A box-active QP (M = I, z = (3, -3), limits [-1, 1]): ``u = (1, -1)`` exactly."""
    problem = build_id_qp(np.eye(2), np.zeros(2), np.array([3.0, -3.0]), None, -1.0, 1.0)
    sol = solve_id_qp(problem)
    assert sol.solver == "osqp" and sol.problem is problem and sol.refined
    np.testing.assert_array_equal(sol.u, [1.0, -1.0])
    assert sol.active_set == (0, 1)


I2 = np.eye(2)
Z2 = np.zeros(2)


@pytest.mark.parametrize(("args", "error", "message"), [
    ((np.ones(2), Z2, Z2, None, -1, 1), ShapeError, "M must have shape (any, any), got shape (2,)"),
    ((np.ones((2, 3)), Z2, Z2, None, -1, 1), ShapeError,
     "M must have shape (2, 2), got shape (2, 3)"),
    ((I2, Z2, np.zeros(3), None, -1, 1), ShapeError,
     "qdd_des must have shape (2,), got shape (3,)"),
    ((I2, Z2, Z2, None, -1, np.ones(3)), ShapeError, "u_max must have shape (2,), got shape (3,)"),
    # 1e-9 > 1e-12 + 1e-10 * 1 (rtol 1e-5 would pass it); 1e-11 on a zero entry > atol 1e-12
    ((np.array([[1.0, 1.0], [1.0 + 1e-9, 1.0]]), Z2, Z2, None, -1, 1), ConfigError,
     "mass matrix M must be symmetric"),
    ((np.array([[1.0, 1e-11], [0.0, 1.0]]), Z2, Z2, None, -1, 1), ConfigError,
     "mass matrix M must be symmetric"),
    ((np.array([[1.0, 2.0], [2.0, 1.0]]), Z2, Z2, None, -1, 1), ConfigError,
     "mass matrix M must be positive definite"),
])
def test_build_names_each_argument(args: tuple[Any, ...], error: type, message: str) -> None:
    with pytest.raises(error, match=full(message)):
        build_id_qp(*args)


def test_unset_bounds_are_infinite() -> None:
    problem = build_id_qp(I2, Z2, Z2, None, None, None)
    np.testing.assert_array_equal(problem.lb, [-np.inf, -np.inf])
    np.testing.assert_array_equal(problem.ub, [np.inf, np.inf])
