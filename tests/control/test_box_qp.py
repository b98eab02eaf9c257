"""Tests of the projected-Newton box QP (Tassa et al. 2014)."""

from __future__ import annotations

import numpy as np
import pytest
from qpsolvers import solve_qp
from scipy import sparse

from ocskills.control.qp.box_qp import BoxQPStatus, box_qp
from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError


def _random_problem(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = 3.0 * rng.standard_normal(n)
    lo = -rng.uniform(0.1, 1.0, n)
    hi = rng.uniform(0.1, 1.0, n)
    return H, g, lo, hi


@pytest.mark.parametrize("seed", range(20))
def test_kkt_conditions_at_solution(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    H, g, lo, hi = _random_problem(rng, n)
    res = box_qp(H, g, lo, hi)
    assert res.success
    x = res.x
    grad = g + H @ x
    tol = 1e-8  # KKT residual tolerance (absolute)
    assert np.all(x >= lo - 1e-15) and np.all(x <= hi + 1e-15)
    inner = (x > lo + tol) & (x < hi - tol)
    assert np.all(np.abs(grad[inner]) < tol)  # stationarity on interior coordinates
    at_lo = x <= lo + tol
    at_hi = x >= hi - tol
    assert np.all(grad[at_lo & ~at_hi] > -tol)  # multiplier of the lower bound >= 0
    assert np.all(grad[at_hi & ~at_lo] < tol)  # multiplier of the upper bound >= 0
    # free set and its factor: L L^T = H_ff (1e-10 relative)
    f = res.free
    Hff = H[np.ix_(f, f)]
    np.testing.assert_allclose(res.chol_free @ res.chol_free.T, Hff, rtol=1e-10, atol=1e-12)
    # clamped dimensions sit at a bound with the gradient pushing outwards
    assert np.all((x[~f] == lo[~f]) | (x[~f] == hi[~f]))


@pytest.mark.parametrize("seed", range(10))
def test_unconstrained_solution_when_no_bound_active(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 8))
    H, g, _, _ = _random_problem(rng, n)
    x_star = -np.linalg.solve(H, g)
    lo = x_star - rng.uniform(0.5, 2.0, n)
    hi = x_star + rng.uniform(0.5, 2.0, n)
    res = box_qp(H, g, lo, hi)
    np.testing.assert_allclose(res.x, x_star, rtol=1e-10, atol=1e-10)  # 1e-10
    assert np.all(res.free)
    res_inf = box_qp(H, g, np.full(n, -np.inf), np.full(n, np.inf))
    np.testing.assert_allclose(res_inf.x, x_star, rtol=1e-10, atol=1e-10)  # 1e-10
    assert res_inf.iterations <= 3  # one Newton step solves an unconstrained QP


@pytest.mark.parametrize("seed", range(15))
def test_matches_osqp(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    n = int(rng.integers(2, 9))
    H, g, lo, hi = _random_problem(rng, n)
    x_ref = solve_qp(sparse.csc_matrix(H), g, lb=lo, ub=hi, solver="osqp", eps_abs=1e-12,
                     eps_rel=1e-12, max_iter=200000, polishing=True, raise_error=False)
    assert x_ref is not None
    res = box_qp(H, g, lo, hi, x0=rng.uniform(lo, hi))
    np.testing.assert_allclose(res.x, x_ref, atol=1e-6)  # 1e-6 against OSQP


def test_all_clamped_and_warm_start() -> None:
    H = np.array([[2.0, 0.5], [0.5, 1.0]])
    g = np.array([-100.0, 100.0])
    res = box_qp(H, g, [-1.0, -1.0], [1.0, 1.0], x0=[1.0, -1.0])
    assert res.status == BoxQPStatus.ALL_CLAMPED
    np.testing.assert_array_equal(res.x, [1.0, -1.0])
    assert not np.any(res.free) and res.chol_free.shape == (0, 0)


def test_indefinite_hessian_reported_not_raised() -> None:
    H = np.array([[1.0, 0.0], [0.0, -1.0]])
    res = box_qp(H, np.zeros(2), [-np.inf, -np.inf], [np.inf, np.inf])
    assert res.status == BoxQPStatus.NOT_POSITIVE_DEFINITE and not res.success


def test_bad_inputs() -> None:
    H = np.eye(2)
    with pytest.raises(BoundsError,
                       match=r"box_qp: lower bound 1 > upper bound 0 at index 0; each lower bound"):
        box_qp(H, np.zeros(2), [1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ShapeError, match=r"g must have shape \(3,\), got shape \(2,\)"):
        box_qp(np.eye(3), np.zeros(2), [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ShapeError, match=r"lower must have shape \(2,\), got shape \(3,\)"):
        box_qp(H, np.zeros(2), [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    with pytest.raises(NonFiniteError,
                       match=r"g must be finite \(no NaN or inf\), found non-finite entries at"):
        box_qp(H, [np.nan, 0.0], [0.0, 0.0], [1.0, 1.0])


def test_default_and_warm_starting_points() -> None:
    """Box centre, the finite bound of a half-bounded box, 0 where unbounded; warm starts
    are projected onto the box, non-finite entries become 0 (exact)."""
    from ocskills.control.qp.box_qp import _initial_point

    lo = np.array([-1.0, 0.5, -np.inf, -np.inf, 2.0])
    hi = np.array([3.0, np.inf, -0.25, np.inf, 2.0])
    np.testing.assert_array_equal(_initial_point(lo, hi, None), [1.0, 0.5, -0.25, 0.0, 2.0])
    warm = np.array([-5.0, 0.0, 7.0, np.inf, 2.0])
    np.testing.assert_array_equal(_initial_point(lo, hi, warm), [-1.0, 0.5, -0.25, 0.0, 2.0])
    inside = np.array([2.5, 9.0, -3.0, -4.0, 2.0])
    np.testing.assert_array_equal(_initial_point(lo, hi, inside), inside)
    np.testing.assert_array_equal(_initial_point(lo, hi, np.array([9.0, 1, -1, 0, 2])),
                                  [3.0, 1.0, -1.0, 0.0, 2.0])


def test_free_set_and_factor_follow_the_returned_point() -> None:
    """One iteration from 0: the Newton step (5, 0.5) is projected to (1, 0.5), where u_1 is
    clamped; the returned free set and factor are those of that point (exact)."""
    H = np.diag([1.0, 4.0])
    res = box_qp(H, np.array([-5.0, -2.0]), -np.ones(2), np.ones(2), max_iter=1)
    np.testing.assert_array_equal(res.x, [1.0, 0.5])
    np.testing.assert_array_equal(res.free, [False, True])
    np.testing.assert_array_equal(res.chol_free, [[2.0]])  # sqrt(H_22)
    both = box_qp(H, np.array([-5.0, -9.0]), -np.ones(2), np.ones(2), max_iter=1)
    np.testing.assert_array_equal(both.x, [1.0, 1.0])
    assert not both.free.any() and both.chol_free.shape == (0, 0)
    with pytest.raises(ConfigError, match=r"^max_iter must be >= 1, got 0$"):
        box_qp(H, np.zeros(2), -np.ones(2), np.ones(2), max_iter=0)


def test_argument_messages_in_full() -> None:
    H, g, lo, hi = np.eye(2), np.zeros(2), [0.0, 0.0], [1.0, 1.0]
    with pytest.raises(ShapeError, match=r"^H must have shape \(2, 2\), got shape \(2, 3\)$"):
        box_qp(np.ones((2, 3)), g, lo, hi)
    with pytest.raises(ShapeError, match=r"^H must have shape \(any, any\), got shape \(2,\)$"):
        box_qp(np.ones(2), g, lo, hi)
    with pytest.raises(ShapeError, match=r"^x0 must have shape \(2,\), got shape \(3,\)$"):
        box_qp(H, g, lo, hi, [0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"^max_iter must be >= 1, got 0$"):
        box_qp(H, g, lo, hi, max_iter=0)
    res = box_qp(H, [-0.5, 0.5], lo, hi, max_iter=1)  # one iteration is a valid budget
    assert res.iterations == 1
