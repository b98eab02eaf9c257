"""OdeDynamics' buffer evaluation equals its public CasADi functions evaluated through DM.

``step``, ``jacobians`` and ``continuous`` evaluate dense copies of ``step_function``,
``jacobian_function`` and ``continuous_function`` straight into numpy arrays; the values must
be exactly those of the public functions (same SX graphs), also for structurally sparse
outputs (Euler steps of linear systems have structural zeros in ``A`` and ``B``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocskills.core import DivergenceError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics


def _sparse_linear(x: ca.SX, u: ca.SX) -> ca.SX:
    return ca.vertcat(x[1], -2.0 * x[0] + u[0], 0.0 * x[2])  # constant third state


def _systems() -> list[OdeDynamics]:
    return [
        OdeDynamics(_sparse_linear, 3, 1, 0.05, "euler", name="sparse_linear"),
        SymbolicModel.from_spec(robot_spec("pendulum")).discrete(0.05, "rk4"),
        SymbolicModel.from_spec(robot_spec("balancer4")).discrete(0.01, "semi_implicit_euler"),
    ]


@pytest.mark.parametrize("index", [0, 1, 2])
@pytest.mark.parametrize("n", [1, 5])
def test_buffer_evaluation_equals_the_public_functions(index: int, n: int) -> None:
    dyn = _systems()[index]
    rng = np.random.default_rng(index)
    X = rng.uniform(-1.0, 1.0, (n, dyn.n_x))
    U = rng.uniform(-1.0, 1.0, (n, dyn.n_u))
    F = dyn.step(X, U)
    A, B = dyn.jacobians(X, U)
    Xd = dyn.continuous(X, U)
    assert F.shape == (n, dyn.n_x) and A.shape == (n, dyn.n_x, dyn.n_x)
    assert B.shape == (n, dyn.n_x, dyn.n_u)
    for i in range(n):
        a_ref, b_ref = (np.asarray(m) for m in dyn.jacobian_function(X[i], U[i]))
        np.testing.assert_array_equal(F[i], np.asarray(dyn.step_function(X[i], U[i]))[:, 0])
        np.testing.assert_array_equal(A[i], a_ref)  # exact: the same SX graph
        np.testing.assert_array_equal(B[i], b_ref)
        np.testing.assert_array_equal(
            Xd[i], np.asarray(dyn.continuous_function(X[i], U[i]))[:, 0])
    # single points: same values without the batch axis
    np.testing.assert_array_equal(dyn.step(X[0], U[0]), F[0])
    a0, b0 = dyn.jacobians(X[0], U[0])
    np.testing.assert_array_equal(a0, A[0])
    np.testing.assert_array_equal(b0, B[0])


def test_non_finite_step_still_raises() -> None:
    dyn = OdeDynamics(lambda x, u: x**2 + u, 1, 1, 1.0, "euler", name="blowup")
    with pytest.raises(DivergenceError,
                       match=r"dynamics step produced non-finite states from finite inputs"):
        dyn.step(np.array([1e300]), np.zeros(1))
    with pytest.raises(DivergenceError,
                       match=r"dynamics step produced non-finite states from finite inputs"):
        dyn.step(np.array([[1.0], [1e300]]), np.zeros((2, 1)))
