"""Tests of the batched trajectory linearization."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from ilqg_lq_problems import AffineDynamics

from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.core.exceptions import DivergenceError, ShapeError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics


@pytest.fixture(scope="module")
def double_pendulum_dynamics() -> OdeDynamics:
    return SymbolicModel.from_spec(robot_spec("double_pendulum")).discrete(0.02, "rk4")


def test_affine_system_is_reproduced_exactly() -> None:
    rng = np.random.default_rng(0)
    A, B, c = rng.standard_normal((3, 3)), rng.standard_normal((3, 2)), rng.standard_normal(3)
    dyn = AffineDynamics(A, B, c)
    X, U = rng.standard_normal((6, 3)), rng.standard_normal((5, 2))
    lin = linearize_trajectory(dyn, X, U)
    assert lin.A.shape == (5, 3, 3) and lin.B.shape == (5, 3, 2) and lin.c.shape == (5, 3)
    np.testing.assert_allclose(lin.A, np.broadcast_to(A, (5, 3, 3)), atol=1e-14)  # exact
    np.testing.assert_allclose(lin.c, np.broadcast_to(c, (5, 3)), atol=1e-13)  # exact


def test_nonlinear_model_against_finite_differences(double_pendulum_dynamics: OdeDynamics) -> None:
    dyn = double_pendulum_dynamics
    rng = np.random.default_rng(1)
    T = 7
    X = rng.uniform(-2, 2, (T + 1, 4))
    U = rng.uniform(-5, 5, (T, 2))
    A, B, c = linearize_trajectory(dyn, X, U)
    # the affine model is exact at the expansion points
    np.testing.assert_allclose(
        np.einsum("tij,tj->ti", A, X[:T]) + np.einsum("tij,tj->ti", B, U) + c,
        dyn.step(X[:T], U), atol=1e-12)  # 1e-12 absolute
    h = 1e-6
    for t in (0, 3, T - 1):
        A_fd = np.column_stack([(dyn.step(X[t] + h * e, U[t]) - dyn.step(X[t] - h * e, U[t]))
                                / (2 * h) for e in np.eye(4)])
        B_fd = np.column_stack([(dyn.step(X[t], U[t] + h * e) - dyn.step(X[t], U[t] - h * e))
                                / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(A[t], A_fd, atol=1e-7)  # central differences, 1e-7
        np.testing.assert_allclose(B[t], B_fd, atol=1e-7)


def test_final_state_optional_and_single_step(double_pendulum_dynamics: OdeDynamics) -> None:
    dyn = double_pendulum_dynamics
    rng = np.random.default_rng(2)
    X, U = rng.standard_normal((4, 4)), rng.standard_normal((3, 2))
    full = linearize_trajectory(dyn, X, U)
    short = linearize_trajectory(dyn, X[:3], U)
    np.testing.assert_array_equal(full.A, short.A)
    one = linearize_trajectory(dyn, X[:2], U[:1])
    assert one.A.shape == (1, 4, 4)
    np.testing.assert_allclose(one.A[0], full.A[0], atol=1e-14)


def test_bad_shapes_and_divergence() -> None:
    dyn = AffineDynamics(np.eye(2), np.ones((2, 1)))
    with pytest.raises(ShapeError, match=r"^X must have shape \(any, 2\), got shape \(5, 3\)"):
        linearize_trajectory(dyn, np.zeros((5, 3)), np.zeros((4, 1)))
    with pytest.raises(ShapeError, match=r"^X must have shape \(5, 2\), got shape \(7, 2\)"):
        linearize_trajectory(dyn, np.zeros((7, 2)), np.zeros((4, 1)))
    with pytest.raises(ShapeError, match=r"^U must have shape \(any, 1\), got shape \(4, 2\)"):
        linearize_trajectory(dyn, np.zeros((5, 2)), np.zeros((4, 2)))
    nan_dyn = AffineDynamics(np.eye(2), np.ones((2, 1)))
    nan_dyn.A = np.full((2, 2), np.nan)  # a model that turns NaN (the constructor rejects NaN)
    with pytest.raises(DivergenceError,
                       match=r"linearization produced non-finite Jacobians or states"):
        linearize_trajectory(nan_dyn, np.zeros((5, 2)), np.zeros((4, 1)))


def test_compiled_dynamics_linearize_in_one_compiled_call(
        double_pendulum_dynamics: OdeDynamics) -> None:
    """A CasADi dynamics is linearized by its compiled function, also for one step: the
    protocol's ``jacobians`` and ``step`` are not called (a spy); same result to 1e-12."""
    dyn = double_pendulum_dynamics
    rng = np.random.default_rng(6)
    X, U = rng.standard_normal((4, 4)), rng.standard_normal((3, 2))
    # the fast path is built once per dynamics object, checking ``step`` at a test point: build
    # it before the spy, so that the test does not depend on an earlier test having built it
    assert compiled_dynamics(dyn) is not None
    calls: list[str] = []
    jacobians, step = dyn.jacobians, dyn.step

    def spy_jacobians(x: Any, u: Any) -> Any:
        calls.append("jacobians")
        return jacobians(x, u)

    def spy_step(x: Any, u: Any) -> Any:
        calls.append("step")
        return step(x, u)

    dyn.jacobians = spy_jacobians  # type: ignore[method-assign]
    dyn.step = spy_step  # type: ignore[method-assign]
    try:
        for T in (1, 3):
            A, B, c = linearize_trajectory(dyn, X[:T + 1], U[:T])
            assert calls == []
            A_ref, B_ref = jacobians(X[:T], U[:T])
            np.testing.assert_allclose(A, A_ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(B, B_ref, rtol=1e-12, atol=1e-12)
    finally:
        del dyn.jacobians, dyn.step


def test_non_finite_step_with_finite_jacobians_raises() -> None:
    """Finite Jacobians but a NaN step (so only ``c`` is non-finite): still a DivergenceError,
    message in full (survivors of session 10: the finiteness test's ``and`` for ``or``)."""

    class _NanStep(AffineDynamics):
        def step(self, x: Any, u: Any) -> Any:
            return np.full(np.shape(x), np.nan)

    with pytest.raises(DivergenceError,
                       match="^linearization produced non-finite Jacobians or states$"):
        linearize_trajectory(_NanStep(np.eye(2), np.ones((2, 1))), np.zeros((5, 2)),
                             np.zeros((4, 1)))


def test_empty_trajectory_of_a_casadi_dynamics(double_pendulum_dynamics: OdeDynamics) -> None:
    """Defect (session 10): ``T = 0`` (only a start state) gave empty arrays for a numpy
    dynamics but CasADi's bare RuntimeError ("Degenerate map operation") for a CasADi one, on
    the compiled and on the protocol path alike; now empty arrays for both."""
    for dyn, n_x, n_u in ((double_pendulum_dynamics, 4, 2),
                          (AffineDynamics(np.eye(3), np.ones((3, 1))), 3, 1)):
        A, B, c = linearize_trajectory(dyn, np.zeros((1, n_x)), np.zeros((0, n_u)))
        assert A.shape == (0, n_x, n_x) and B.shape == (0, n_x, n_u) and c.shape == (0, n_x)
