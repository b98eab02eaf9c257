"""Tests of the projected-Newton box QP (Tassa et al. 2014)."""

from __future__ import annotations

import numpy as np
import pytest
from qpsolvers import solve_qp
from scipy import sparse

from ocskills.control.qp.box_qp import BoxQPStatus, box_qp, box_qp_core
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


def _solve_both(H: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                x0: np.ndarray) -> list:
    """The same problem through ``box_qp`` and ``box_qp_core``, each with its defaults."""
    return [box_qp(H, g, lo, hi, x0), box_qp_core(H, g, lo, hi, x0.copy())]


def test_default_min_grad_and_min_rel_improve_by_their_effect() -> None:
    """H = I, g = (0.3, 0) on [-1, 1]^2: one Newton step to the optimum (-0.3, 0), whose
    gradient is 0 exactly, so iteration 2 stops with SMALL_GRADIENT (exact). The free
    gradient at the start has norm 0.3, so a ``min_grad`` >= 0.3 would stop at iteration 1;
    from x0 = (-0.5, 0) the objective improves by 0.02 < |f(x0)| = 0.025, so a
    ``min_rel_improve`` >= 0.8 would report SMALL_IMPROVEMENT."""
    H, g, lo, hi = np.eye(2), np.array([0.3, 0.0]), -np.ones(2), np.ones(2)
    for x0 in (np.zeros(2), np.array([-0.5, 0.0])):
        for res in _solve_both(H, g, lo, hi, x0):
            np.testing.assert_array_equal(res.x, [-0.3, 0.0])
            assert res.status == BoxQPStatus.SMALL_GRADIENT and res.iterations == 2
            assert res.value == pytest.approx(-0.045, rel=1e-15, abs=0.0)
            np.testing.assert_array_equal(res.free, [True, True])
            np.testing.assert_array_equal(res.chol_free, np.eye(2))


def test_default_line_search_backtracks_to_the_bound() -> None:
    """1-D, H = 1, g = -100 on [-1, 1] from 0: the Newton step 100 is clipped to 1, with
    Armijo ratio (f(1) - f(0)) / (s g d) = 99.5 / (10^4 s) >= 0.1 first at s = 0.6^5
    (s = 0.6^4 gives 0.077): five backtracks (a ``min_step`` above 0.6^5 would give up,
    an Armijo fraction above 1 accepts no step); the point 1 is then clamped (ALL_CLAMPED
    at iteration 2, objective 0.5 - 100, exact)."""
    H, g, lo, hi = np.eye(1), np.array([-100.0]), -np.ones(1), np.ones(1)
    for res in _solve_both(H, g, lo, hi, np.zeros(1)):
        np.testing.assert_array_equal(res.x, [1.0])
        assert res.status == BoxQPStatus.ALL_CLAMPED and res.iterations == 2
        assert res.value == -99.5
        assert not res.free.any() and res.chol_free.shape == (0, 0)
    from ocskills.control.qp.box_qp import _projected_line_search

    # the accepted step is 0.6^5: with min_step between 0.6^5 and 0.6^4 the search gives up
    found = _projected_line_search(H, g, lo, hi, np.zeros(1), np.array([100.0]), -1e4, 0.0,
                                   0.6, 0.6**4.5, 0.1)
    assert found is None


def test_default_iteration_budget_on_a_zigzagging_problem() -> None:
    """An ill-conditioned 5-D problem (seed 95, condition ~1e8) on which the free set zig-zags
    between two bounds: the projected Newton iteration needs ~240 iterations, so both
    entry points stop at the default budget of 100 (MAX_ITERATIONS, still a success), and
    with a larger budget reach the optimum (KKT residual 1e-6 relative to |g|)."""
    rng = np.random.default_rng(95)
    M = rng.standard_normal((5, 5)) * np.logspace(0, 4, 5)
    H, g = M @ M.T, 100.0 * rng.standard_normal(5)
    lo, hi = -np.ones(5), np.ones(5)
    for res in _solve_both(H, g, lo, hi, np.zeros(5)):
        assert res.status == BoxQPStatus.MAX_ITERATIONS and res.iterations == 100
        assert res.success
    full = box_qp(H, g, lo, hi, max_iter=1000)
    assert 100 < full.iterations < 1000 and full.status == BoxQPStatus.SMALL_GRADIENT
    grad = g + H @ full.x
    tol = 1e-6 * np.abs(g).max()
    inner = (full.x > lo) & (full.x < hi)
    assert np.all(np.abs(grad[inner]) < tol)
    assert np.all(grad[full.x == lo] > -tol) and np.all(grad[full.x == hi] < tol)


def test_zero_gradient_at_a_bound_is_free() -> None:
    """H = I, g = (1, -1) on [-1, 1]^2: the optimum (-1, 1) is on both bounds with gradient
    exactly 0 there (multipliers 0); a dimension is clamped only when the gradient pushes
    outwards strictly (Tassa's ``(x <= lo & g > 0) | (x >= hi & g < 0)``), so both stay free
    (exact): from the optimum itself one iteration, from 0 one Newton step and a second
    iteration that sees the zero gradient."""
    H, g, lo, hi = np.eye(2), np.array([1.0, -1.0]), -np.ones(2), np.ones(2)
    for x0, iterations in ((np.array([-1.0, 1.0]), 1), (np.zeros(2), 2)):
        for res in _solve_both(H, g, lo, hi, x0):
            np.testing.assert_array_equal(res.x, [-1.0, 1.0])
            assert res.status == BoxQPStatus.SMALL_GRADIENT and res.iterations == iterations
            assert res.value == -1.0  # 0.5 (1 + 1) + (-1 - 1), also when no step was taken
            np.testing.assert_array_equal(res.free, [True, True])
            np.testing.assert_array_equal(res.chol_free, np.eye(2))


def test_not_positive_definite_result_by_both_entry_points() -> None:
    """H = diag(1, -1), g = 0, no bounds, from (0.5, 0.5): the first factorisation fails, so
    the result is the start point (objective 0.5 (0.25 - 0.25) = 0), all dimensions free,
    an empty factor and NOT_POSITIVE_DEFINITE at iteration 1 (exact)."""
    H, g = np.diag([1.0, -1.0]), np.zeros(2)
    lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
    for res in _solve_both(H, g, lo, hi, np.array([0.5, 0.5])):
        assert res.status == BoxQPStatus.NOT_POSITIVE_DEFINITE and res.iterations == 1
        np.testing.assert_array_equal(res.x, [0.5, 0.5])
        assert res.value == 0.0 and res.free.all() and res.chol_free.shape == (0, 0)


def test_small_improvement_stop() -> None:
    """The problem of the default test from x0 = (-0.5, 0) with ``min_rel_improve = 0.9``:
    the first step improves the objective by 0.02 < 0.9 |f(x0)| = 0.0225, so iteration 2
    stops with SMALL_IMPROVEMENT at the optimum (-0.3, 0) (exact)."""
    H, g, lo, hi = np.eye(2), np.array([0.3, 0.0]), -np.ones(2), np.ones(2)
    res = box_qp(H, g, lo, hi, [-0.5, 0.0], min_rel_improve=0.9)
    assert res.status == BoxQPStatus.SMALL_IMPROVEMENT and res.iterations == 2
    np.testing.assert_array_equal(res.x, [-0.3, 0.0])
    assert res.success and res.free.all()


def test_step_too_small_stop() -> None:
    """The backtracking problem with ``min_step = 0.1``: the Armijo step 0.6^5 = 0.078 is
    below it, so iteration 1 stops with STEP_TOO_SMALL at the start point 0 (exact)."""
    res = box_qp(np.eye(1), [-100.0], [-1.0], [1.0], min_step=0.1)
    assert res.status == BoxQPStatus.STEP_TOO_SMALL and res.iterations == 1
    np.testing.assert_array_equal(res.x, [0.0])
    assert res.value == 0.0 and res.success
