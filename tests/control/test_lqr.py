"""python-control LQR wrappers: closed forms, stabilization, errors, linearization."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.lq.lqr import dlqr, linearize, lqr
from ocskills.core.exceptions import ConfigError, ShapeError, SolverError


@pytest.mark.parametrize(("a", "b", "q", "r"), [(1.0, 1.0, 1.0, 1.0), (-0.5, 2.0, 3.0, 0.1)])
def test_scalar_continuous_closed_form(a: float, b: float, q: float, r: float) -> None:
    # CARE 2 a S - S^2 b^2 / r + q = 0, stabilizing root; K = b S / r
    S = r * (a + np.sqrt(a**2 + b**2 * q / r)) / b**2
    res = lqr([[a]], [[b]], [[q]], [[r]])
    assert res.S[0, 0] == pytest.approx(S, rel=1e-10)  # tolerance 1e-10 relative
    assert res.K[0, 0] == pytest.approx(b * S / r, rel=1e-10)
    assert res.eigenvalues[0].real == pytest.approx(a - b * b * S / r, rel=1e-10)
    assert res.stable and not res.discrete
    assert res.feedback[0, 0] == -res.K[0, 0]


@pytest.mark.parametrize(("a", "b", "q", "r"), [(1.2, 1.0, 1.0, 1.0), (0.5, 0.3, 2.0, 0.5)])
def test_scalar_discrete_closed_form(a: float, b: float, q: float, r: float) -> None:
    # DARE b^2 S^2 + (r - q b^2 - a^2 r) S - q r = 0, positive root; K = a b S / (r + b^2 S)
    m = r - q * b**2 - a**2 * r
    S = (-m + np.sqrt(m**2 + 4 * b**2 * q * r)) / (2 * b**2)
    res = dlqr([[a]], [[b]], [[q]], [[r]])
    assert res.S[0, 0] == pytest.approx(S, rel=1e-10)  # tolerance 1e-10 relative
    K = a * b * S / (r + b**2 * S)
    assert res.K[0, 0] == pytest.approx(K, rel=1e-10)
    assert abs(res.eigenvalues[0]) == pytest.approx(abs(a - b * K), rel=1e-10)
    assert res.stable and res.discrete


def test_unstable_system_is_stabilized() -> None:
    rng = np.random.default_rng(0)
    A = rng.standard_normal((4, 4)) + 1.0 * np.eye(4)
    B = rng.standard_normal((4, 2))
    assert np.max(np.linalg.eigvals(A).real) > 0  # open loop unstable
    res = lqr(A, B, np.eye(4), np.eye(2))
    assert np.max(np.linalg.eigvals(A - B @ res.K).real) < 0
    np.testing.assert_allclose(np.sort_complex(res.eigenvalues),
                               np.sort_complex(np.linalg.eigvals(A - B @ res.K)), atol=1e-9)
    # CARE residual A^T S + S A - S B R^-1 B^T S + Q = 0 (1e-9 absolute)
    S = res.S
    assert np.abs(A.T @ S + S @ A - S @ B @ B.T @ S + np.eye(4)).max() < 1e-9


def test_pendulum_upright_balanced_by_dlqr() -> None:
    from ocskills.robots.catalog import robot_spec
    from ocskills.symbolic.model import SymbolicModel

    dyn = SymbolicModel.from_spec(robot_spec("pendulum")).discrete(0.01, "rk4")
    A, B = linearize(dyn, np.zeros(2), np.zeros(1))
    assert np.max(np.abs(np.linalg.eigvals(A))) > 1.0  # upright is unstable
    res = dlqr(A, B, np.diag([10.0, 1.0]), [[0.1]])
    assert res.stable
    x = np.array([0.2, 0.0])
    for _ in range(500):  # 5 s on the nonlinear model
        x = dyn.step(x, res.feedback @ x)
    assert np.abs(x).max() < 1e-3


def test_linearize_checks_equilibrium() -> None:
    from ocskills.robots.catalog import robot_spec
    from ocskills.symbolic.model import SymbolicModel

    dyn = SymbolicModel.from_spec(robot_spec("pendulum")).discrete(0.01, "rk4")
    with pytest.raises(ConfigError, match="not an equilibrium"):
        linearize(dyn, np.array([0.5, 0.0]), np.zeros(1))
    A, B = linearize(dyn, np.array([0.5, 0.0]), np.zeros(1), equilibrium_tol=None)
    eps = 1e-6  # central differences, tolerance 1e-6
    fd = np.column_stack([(dyn.step(np.array([0.5, 0.0]) + eps * e, np.zeros(1))
                           - dyn.step(np.array([0.5, 0.0]) - eps * e, np.zeros(1))) / (2 * eps)
                          for e in np.eye(2)])
    np.testing.assert_allclose(A, fd, rtol=1e-6, atol=1e-8)
    assert B.shape == (2, 1)


def test_errors_are_package_errors() -> None:
    with pytest.raises(SolverError,
                       match=r"lqr failed: Failed to") as info:  # uncontrollable unstable mode
        lqr(np.diag([1.0, -1.0]), [[0.0], [1.0]], np.eye(2), [[1.0]])
    assert info.value.__cause__ is not None
    with pytest.raises(SolverError,
                       match=r"dlqr failed: Failed to find a finite solution\.; \(A, B\) must be"):
        dlqr(np.diag([2.0, 0.5]), [[0.0], [1.0]], np.eye(2), [[1.0]])
    with pytest.raises(ShapeError, match="B"):
        lqr(np.eye(2), np.ones((3, 1)), np.eye(2), [[1.0]])
    with pytest.raises(ConfigError, match="R must be"):
        lqr(np.eye(2), np.ones((2, 1)), np.eye(2), [[-1.0]])
    with pytest.raises(ConfigError, match="Q must be"):
        dlqr(np.eye(2), np.ones((2, 1)), -np.eye(2), [[1.0]])
