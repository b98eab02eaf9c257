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
