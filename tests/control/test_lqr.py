"""python-control LQR wrappers: closed forms, stabilization, errors, linearization."""

from __future__ import annotations

from collections.abc import Callable

import control
import numpy as np
import pytest

from ocskills.control.lq.lqr import dlqr, linearize, lqr
from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.core.types import FloatArray


@pytest.mark.parametrize(("a", "b", "q", "r"), [(1.0, 1.0, 1.0, 1.0), (-0.5, 2.0, 3.0, 0.1)])
def test_scalar_continuous_closed_form(a: float, b: float, q: float, r: float) -> None:
    # CARE 2 a S - S^2 b^2 / r + q = 0, stabilizing root; K = b S / r
    S = r * (a + np.sqrt(a**2 + b**2 * q / r)) / b**2
    res = lqr([[a]], [[b]], [[q]], [[r]])
    assert res.S[0, 0] == pytest.approx(S, rel=1e-10)  # tolerance 1e-10 relative
    assert res.K[0, 0] == pytest.approx(b * S / r, rel=1e-10)
    assert res.eigenvalues[0].real == pytest.approx(a - b * b * S / r, rel=1e-10)
    assert res.stable and res.discrete is False
    assert res.eigenvalues.dtype == np.complex128  # as documented (complex), real or not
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
                       match=r"^lqr failed: Failed to") as info:  # uncontrollable unstable mode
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


class _Offset:
    """``x' = x + u + d``: every state an equilibrium of residual ``|d|`` (integer Jacobians)."""

    n_x, n_u, dt = 2, 2, 0.1

    def __init__(self, d: float) -> None:
        self.d = d

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return x + u + self.d

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(2, dtype=int), np.eye(2, dtype=int)


def test_linearize_equilibrium_tolerance_and_arguments() -> None:
    x = np.array([3.0, -2.0])  # a fixed point away from the origin: |f(x) - x|, not |f(x) + x|
    A, B = linearize(_Offset(0.0), x, np.zeros(2))
    assert A.dtype == np.float64 and B.dtype == np.float64  # documented float64 (int Jacobians)
    np.testing.assert_array_equal(A, np.eye(2))
    linearize(_Offset(0.5), x, np.zeros(2), equilibrium_tol=0.5)  # |d| = tol exactly: accepted
    with pytest.raises(ConfigError, match=(
            r"^\(x, u\) is not an equilibrium: \|\|f\(x, u\) - x\|\|_inf = 0\.001 > 1e-06; "
            r"pass equilibrium_tol=None to linearize anyway$")):
        linearize(_Offset(1e-3), x, np.zeros(2))  # default tolerance 1e-6
    with pytest.raises(ShapeError, match=r"^x must have shape \(2,\)"):
        linearize(_Offset(0.0), np.zeros(3), np.zeros(2))
    with pytest.raises(ShapeError, match=r"^u must have shape \(2,\)"):
        linearize(_Offset(0.0), x, np.zeros(1))


@pytest.mark.parametrize("discrete", [False, True])
def test_cross_weight_against_scipy_are(discrete: bool) -> None:
    import scipy.linalg

    rng = np.random.default_rng(2)
    A = (0.9 * np.eye(3) if discrete else np.eye(3)) + 0.2 * rng.standard_normal((3, 3))
    B = rng.standard_normal((3, 2))
    Q, R = np.diag([2.0, 1.0, 0.5]), np.diag([1.0, 0.3])
    N = 0.1 * rng.standard_normal((3, 2))  # small enough that [[Q, N], [N^T, R]] stays PD
    res = (dlqr if discrete else lqr)(A, B, Q, R, N)
    if discrete:
        S = scipy.linalg.solve_discrete_are(A, B, Q, R, s=N)
        K = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A + N.T)
    else:
        S = scipy.linalg.solve_continuous_are(A, B, Q, R, s=N)
        K = np.linalg.solve(R, B.T @ S + N.T)
    np.testing.assert_allclose(res.S, S, rtol=1e-8)  # tolerance 1e-8 relative
    np.testing.assert_allclose(res.K, K, rtol=1e-8)
    assert res.discrete is discrete and res.eigenvalues.dtype == np.complex128
    plain = (dlqr if discrete else lqr)(A, B, Q, R)
    assert np.abs(plain.K - res.K).max() > 1e-3  # N is a real change of the gain
    with pytest.raises(ShapeError, match=r"^N must have shape \(3, 2\)"):
        (dlqr if discrete else lqr)(A, B, Q, R, N.T)


def test_matrix_arguments_are_named_and_bounded() -> None:
    A, B = np.array([[0.0, 1.0], [2.0, -1.0]]), np.array([[0.0], [1.0]])
    # one input as a 1-D B is the column B (exactly the same computation)
    column = lqr(A, B, np.eye(2), [[1.0]]).K
    np.testing.assert_array_equal(lqr(A, B[:, 0], np.eye(2), 1.0).K, column)
    assert lqr(A, B, np.diag([1.0, 0.0]), [[1.0]]).stable  # PSD with a zero eigenvalue
    # round-off below 0 is tolerated down to -1e-12 inclusive (eigvalsh is exact on a diagonal)
    assert lqr(A, B, np.diag([1.0, -1e-12]), [[1.0]]).stable
    with pytest.raises(ConfigError, match=r"^Q must be symmetric positive semi-definite$"):
        lqr(A, B, np.diag([1.0, -2e-12]), [[1.0]])
    with pytest.raises(ConfigError, match=r"^Q must be symmetric positive semi-definite$"):
        lqr(A, B, [[1.0, 0.5], [0.0, 1.0]], [[1.0]])
    for R in ([[0.0]], [[-1.0]]):
        with pytest.raises(ConfigError, match=r"^R must be symmetric positive definite$"):
            lqr(A, B, np.eye(2), R)
    with pytest.raises(ShapeError, match=r"^A must have shape \(any, any\), got shape \(2,\)"):
        lqr(np.ones(2), B, np.eye(2), [[1.0]])
    with pytest.raises(ShapeError, match=r"^A must have shape \(2, 2\), got shape \(2, 3\)"):
        lqr(np.ones((2, 3)), B, np.eye(2), [[1.0]])
    with pytest.raises(ShapeError, match=r"^B must have shape \(2, any\)"):
        lqr(A, np.ones((3, 1)), np.eye(2), [[1.0]])
    with pytest.raises(ShapeError, match=r"^Q must have shape \(2, 2\)"):
        lqr(A, B, np.eye(3), [[1.0]])
    with pytest.raises(ShapeError, match=r"^R must have shape \(1, 1\)"):
        lqr(A, B, np.eye(2), np.eye(2))


def test_solver_failures_name_the_function() -> None:
    from ocskills.control.lq.lqr import _solve

    with pytest.raises(SolverError, match=(
            r"^lqr failed: .*; \(A, B\) must be stabilizable and \(Q, A\) detectable "
            r"\(no unobservable modes on the stability boundary\)$")):
        lqr(np.diag([1.0, -1.0]), [[0.0], [1.0]], np.eye(2), [[1.0]])

    Triple = tuple[FloatArray, FloatArray, FloatArray]

    def returning(K: float, S: float, e: float) -> Callable[..., Triple]:
        return lambda *args: (np.array([[K]]), np.array([[S]]), np.array([e]))

    ok = _solve(returning(1.0, 1.0, -1.0), False, [[0.0]], [[1.0]], [[1.0]], [[1.0]], None)
    assert ok.stable and ok.K[0, 0] == 1.0
    for fn in (returning(np.nan, 1.0, -1.0), returning(1.0, np.inf, -1.0),
               returning(1.0, 1.0, 0.0)):  # a gain or S not finite; an eigenvalue on the axis
        with pytest.raises(SolverError, match=r"^lqr returned no stabilizing solution \(closed"):
            _solve(fn, False, [[0.0]], [[1.0]], [[1.0]], [[1.0]], None)

    def mismatched(*args: object) -> Triple:
        raise control.ControlDimension("inconsistent")

    with pytest.raises(ShapeError, match=r"^dlqr matrices must have shape \(1, 1\)"):
        _solve(mismatched, True, [[0.0]], [[1.0]], [[1.0]], [[1.0]], None)
    with pytest.raises(SolverError, match=r"^dlqr returned no stabilizing solution"):
        _solve(returning(1.0, 1.0, 1.0), True, [[0.0]], [[1.0]], [[1.0]], [[1.0]],
               None)
