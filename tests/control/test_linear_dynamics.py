"""LinearDynamics: the Dynamics protocol for x' = A x + B u + c, with input validation."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.dynamics.linear_dynamics import LinearDynamics, random_lq_problem
from ocskills.core import ConfigError, Dynamics, NonFiniteError, ShapeError


def test_step_and_jacobians_single_and_batched() -> None:
    rng = np.random.default_rng(0)
    A, B, c = rng.standard_normal((3, 3)), rng.standard_normal((3, 2)), rng.standard_normal(3)
    dyn = LinearDynamics(A, B, c)
    assert isinstance(dyn, Dynamics)
    X, U = rng.standard_normal((5, 3)), rng.standard_normal((5, 2))
    np.testing.assert_allclose(dyn.step(X, U), X @ A.T + U @ B.T + c, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dyn.step(X[2], U[2]), A @ X[2] + B @ U[2] + c, atol=1e-14)
    Ab, Bb = dyn.jacobians(X, U)
    assert Ab.shape == (5, 3, 3) and Bb.shape == (5, 3, 2)
    np.testing.assert_array_equal(Ab[4], A)


def test_bad_input() -> None:
    with pytest.raises(ShapeError, match=r"A must have shape \(2, 2\), got shape \(2, 3\)"):
        LinearDynamics(np.zeros((2, 3)), np.zeros((2, 1)))
    with pytest.raises(ShapeError, match=r"B must have shape \(2, any\), got shape \(3, 1\)"):
        LinearDynamics(np.eye(2), np.zeros((3, 1)))
    with pytest.raises(NonFiniteError,
                       match=r"A must be finite \(no NaN or inf\), found non-finite entries at"):
        LinearDynamics(np.full((2, 2), np.nan), np.zeros((2, 1)))
    with pytest.raises(ConfigError, match=r"dt must be a positive time step \[s\], got 0\.0"):
        LinearDynamics(np.eye(2), np.zeros((2, 1)), dt=0.0)


def test_random_lq_problem_spectral_radius() -> None:
    for unstable, radius in ((False, 0.9), (True, 1.15)):
        dyn, cost, x0 = random_lq_problem(3, unstable=unstable)
        assert np.max(np.abs(np.linalg.eigvals(dyn.A))) == pytest.approx(radius, rel=1e-12)
        assert cost.horizon == 20 and x0.shape == (4,)


def test_random_lq_problem_is_the_documented_draw() -> None:
    # the docstring's construction transcribed draw by draw from the same seed (exact):
    # A scaled to spectral radius 0.9, c = 0.1 N(0, 1), Q_t = L L^T / n_x + 0.01 I,
    # R_t = L L^T / n_u + 0.1 I, x_ref ~ N(0, 1), u_ref = 0.3 N(0, 1), then x0 ~ N(0, 1);
    # defaults n_x = 4, n_u = 2, T = 20, stable
    dyn, cost, x0 = random_lq_problem(5)
    rng = np.random.default_rng(5)
    M = rng.standard_normal((4, 4))
    A = M * (0.9 / np.max(np.abs(np.linalg.eigvals(M))))
    B = rng.standard_normal((4, 2))
    c = 0.1 * rng.standard_normal(4)
    Ls = rng.standard_normal((21, 4, 4))
    Lr = rng.standard_normal((20, 2, 2))
    x_ref = rng.standard_normal((21, 4))
    u_ref = 0.3 * rng.standard_normal((20, 2))
    np.testing.assert_array_equal(dyn.A, A)
    np.testing.assert_array_equal(dyn.B, B)
    np.testing.assert_array_equal(dyn.c, c)
    np.testing.assert_allclose(cost.Q, Ls @ np.swapaxes(Ls, 1, 2) / 4 + 0.01 * np.eye(4),
                               rtol=1e-14, atol=1e-15)  # matmul vs einsum: round-off
    np.testing.assert_allclose(cost.R, Lr @ np.swapaxes(Lr, 1, 2) / 2 + 0.1 * np.eye(2),
                               rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(cost.x_ref, x_ref)
    np.testing.assert_array_equal(cost.u_ref, u_ref)
    np.testing.assert_array_equal(x0, rng.standard_normal(4))
    # the seed decides the draw: the same seed again gives the same problem
    dyn2, cost2, x02 = random_lq_problem(5)
    np.testing.assert_array_equal(dyn2.A, dyn.A)
    np.testing.assert_array_equal(cost2.Q, cost.Q)
    np.testing.assert_array_equal(x02, x0)
    assert dyn.n_u == 2 and cost.n_u == 2 and cost.horizon == 20


def test_constructor_defaults_and_messages_in_full() -> None:
    dyn = LinearDynamics([[1, 0], [0, 1]], [[0], [1]])  # integer lists converted
    assert dyn.dt == 0.1 and isinstance(dyn.dt, float)
    assert dyn.A.dtype == np.float64 and (dyn.n_x, dyn.n_u) == (2, 1)
    np.testing.assert_array_equal(dyn.c, [0.0, 0.0])
    assert LinearDynamics(np.eye(2), np.ones((2, 1)), dt=np.float32(0.5)).dt == 0.5  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^A must have shape \(any, any\), got shape \(2,\)$"):
        LinearDynamics(np.ones(2), np.zeros((2, 1)))
    with pytest.raises(ShapeError, match=r"^c must have shape \(2,\), got shape \(3,\)$"):
        LinearDynamics(np.eye(2), np.zeros((2, 1)), np.zeros(3))
    for bad in (-0.1, np.inf, np.nan):
        with pytest.raises(ConfigError, match=rf"^dt must be a positive time step \[s\], got "
                                              rf"{bad}$"):
            LinearDynamics(np.eye(2), np.zeros((2, 1)), dt=bad)
