"""Inverse dynamics control, eq. (5.1), at its branches and argument checks.

Written against the survivors of the mutation run of ``control/tracking/controllers.py``
(``docs/mutation/control_tracking_local_validation.md``): every argument's name and shape in
the full message, the square-but-singular actuation matrix (least squares, not ``S^-1``), and
the policy passing its ``S``, ``W`` and torque limits on an underactuated toy model whose
least-squares solution is known by hand. Deterministic; tolerances next to each check.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from exact_message import full

from ocskills.control.tracking.controllers import (
    DesiredTrajectory,
    InverseDynamicsPolicy,
    inverse_dynamics_torque,
    pd_acceleration,
)
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray

M2 = np.array([[2.0, 0.3], [0.3, 1.0]])


@pytest.mark.parametrize(("args", "message"), [
    ((np.ones(2), np.zeros(2), np.zeros(2)), "M must have shape (any, any), got shape (2,)"),
    ((np.ones((2, 3)), np.zeros(2), np.zeros(2)), "M must have shape (2, 2), got shape (2, 3)"),
    ((M2, np.zeros(3), np.zeros(2)), "n must have shape (2,), got shape (3,)"),
    ((M2, np.zeros(2), np.zeros(1)), "z must have shape (2,), got shape (1,)"),
    ((M2, np.zeros(2), np.zeros(2), np.ones((3, 1))), "S must have shape (2, any), got shape "
                                                      "(3, 1)"),
])
def test_inverse_dynamics_names_each_argument(args: tuple[Any, ...], message: str) -> None:
    with pytest.raises(ShapeError, match=full(message)):
        inverse_dynamics_torque(*args)


def test_a_wide_mass_matrix_is_refused_by_its_rows() -> None:
    with pytest.raises(ShapeError, match=full("M must have shape (3, 3), got shape (3, 2)")):
        inverse_dynamics_torque(np.ones((3, 2)), np.zeros(3), np.zeros(3))


def test_a_square_singular_actuation_is_least_squares() -> None:
    """``S = [[1, 1], [1, 1]]`` is square but of rank 1: not invertible, so the weighted
    least-squares branch runs, and it refuses ``S`` for its rank (``H`` singular); so it does
    for ``S = 0`` (rank 0, also with one joint) and an over-actuated ``S`` (3 controls)."""
    with pytest.raises(ConfigError, match=r"^the actuation matrix S \(with the weight W\) must "
                                          r"have full column rank .*rank 1 < n_u = 2$"):
        inverse_dynamics_torque(M2, np.zeros(2), np.zeros(2), np.ones((2, 2)))
    with pytest.raises(ConfigError, match=r"rank 0 < n_u = 2$"):
        inverse_dynamics_torque(M2, np.zeros(2), np.zeros(2), np.zeros((2, 2)))
    with pytest.raises(ConfigError, match=r"rank 0 < n_u = 1$"):  # one joint, S = 0
        inverse_dynamics_torque(np.eye(1), np.zeros(1), np.zeros(1), np.zeros((1, 1)))
    # over-actuated (n_u = 3 > n_q = 2, rank 2): no unique solution, refused like the others
    with pytest.raises(ConfigError, match=r"rank 2 < n_u = 3$"):
        inverse_dynamics_torque(M2, np.zeros(2), np.zeros(2),
                                np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]))
    # a square invertible S: S^-1 (M z + n) (1e-12)
    S = np.array([[2.0, 0.0], [1.0, 1.0]])
    z, n = np.array([1.0, -1.0]), np.array([0.5, 0.2])
    np.testing.assert_allclose(inverse_dynamics_torque(M2, n, z, S),
                               np.linalg.solve(S, M2 @ z + n), rtol=0, atol=1e-12)


class _Toy:
    """Two joints, the first actuated: ``M = [[2, 0.5], [0.5, 1]]``, ``n = (q_0, 0)``,
    ``S = e_0``."""

    actuation_matrix: FloatArray = np.array([[1.0], [0.0]])

    def mass_matrix(self, q: Any) -> FloatArray:
        return np.array([[2.0, 0.5], [0.5, 1.0]])

    def bias(self, q: Any, qd: Any) -> FloatArray:
        return np.array([float(np.asarray(q)[0]), 0.0])


def _least_squares(z: FloatArray, q0: float, W: FloatArray) -> float:
    """``argmin_u ||M^-1 (S u - n) - z||_W^2`` of the toy by its scalar normal equation."""
    M = _Toy().mass_matrix(None)
    a = np.linalg.solve(M, [1.0, 0.0])
    return float(a @ W @ (z + np.linalg.solve(M, [q0, 0.0])) / (a @ W @ a))


def test_underactuated_policy_uses_its_actuation_weight_and_limits() -> None:
    """The policy solves with its own ``S`` (one control) and ``W``: the scalar normal
    equation of the toy by hand (1e-12); the weight changes the answer (by more than 0.1);
    clipped to ``[-1, 3]`` exactly."""
    y = np.array([[1.0, 0.5], [1.0, 0.5]])
    traj = DesiredTrajectory(y, np.zeros((2, 2)), np.zeros((2, 2)))
    x = np.array([0.25, 0.0, 0.0, 0.0])  # q = (0.25, 0), at rest
    z = 2.0 * (y[0] - x[:2])
    W = np.diag([3.0, 5.0])
    pol = InverseDynamicsPolicy(_Toy(), traj, 2.0, 1.0, weight=[3.0, 5.0], u_low=-10.0,
                                u_high=10.0)
    u = pol.act(x, 0)
    assert u.shape == (1,)
    assert u[0] == pytest.approx(_least_squares(z, 0.25, W), abs=1e-12)
    assert abs(u[0] - _least_squares(z, 0.25, np.eye(2))) > 0.1
    assert -10.0 < u[0] < 10.0
    low = InverseDynamicsPolicy(_Toy(), traj, 2.0, 1.0, u_low=-1.0, u_high=0.1)
    assert low.act(x, 0).tolist() == [0.1]
    high = InverseDynamicsPolicy(_Toy(), traj, -2.0, 1.0, u_low=-0.1, u_high=3.0)
    assert high.act(x, 0).tolist() == [-0.1]


def test_feedforward_adds_the_desired_acceleration_only_when_asked() -> None:
    y = np.zeros((2, 2))
    ydd = np.array([[1.0, -2.0], [1.0, -2.0]])
    traj = DesiredTrajectory(y, np.zeros((2, 2)), ydd)
    x = np.zeros(4)
    with_ff = InverseDynamicsPolicy(_Toy(), traj, 1.0, 1.0, feedforward=True)
    without = InverseDynamicsPolicy(_Toy(), traj, 1.0, 1.0, feedforward=False)
    np.testing.assert_array_equal(with_ff.desired_acceleration(x, 0), ydd[0])
    np.testing.assert_array_equal(without.desired_acceleration(x, 0), np.zeros(2))
    z = pd_acceleration(np.zeros(2), np.zeros(2), np.ones(2), np.ones(2), np.full(2, 2.0),
                        np.full(2, 3.0))
    np.testing.assert_array_equal(z, [5.0, 5.0])  # no ydd: the PD part alone
