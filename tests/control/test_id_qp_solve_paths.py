"""The torque-constrained inverse-dynamics QP's less travelled paths (ch. 5, eq. (5.1)).

Written against the survivors of the mutation runs of ``control/tracking/id_qp.py``
(``docs/mutation/control_tracking_local_validation.md``, session 10): the fall-back to OSQP's
answer when the active-set refinement fails, OSQP's own settings and bounds, a problem edited
after building (no bounds, a sparse ``P``), backend answers without box multipliers or with a
non-finite ``x``, the data limit at equality, the floating-point notices, a control matrix
without columns. The truths: an independent brute-force solve over all ``3^n`` active sets, the
unconstrained optimum equal to computed torque ``M qdd_des + n``, exact floats on the active-set
thresholds, messages in full. Deterministic (seeds stated); tolerances next to each check.
"""

from __future__ import annotations

import itertools
import warnings
from typing import Any

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp
from exact_message import full

import ocskills.control.tracking.id_qp as id_qp
from ocskills.control.qp.box_kkt import refine_box_qp
from ocskills.control.tracking.controllers import inverse_dynamics_torque
from ocskills.control.tracking.id_qp import IdQpError, IdQpProblem, build_id_qp, solve_id_qp
from ocskills.core.exceptions import BoundsError, ConfigError
from ocskills.core.types import FloatArray

LB3 = np.array([-2.0, -1.5, -3.0])
UB3 = np.array([1.0, 2.0, 0.5])


def _coupled_problem() -> tuple[IdQpProblem, FloatArray, FloatArray]:
    """Seed 2: a coupled 3-joint QP whose optimum has one control at its lower bound, one at
    its upper bound and one free, so that clipping the unconstrained torque is not optimal."""
    rng = np.random.default_rng(2)
    L = rng.normal(size=(3, 3))
    M = L @ L.T + np.eye(3)
    n, z = rng.normal(size=3), 3.0 * rng.normal(size=3)
    return build_id_qp(M, n, z, None, LB3, UB3), M, M @ z + n


def _brute_force(problem: IdQpProblem) -> FloatArray:
    """The box QP's minimiser by enumerating every active set (lower, free, upper per control):
    the feasible stationary point of lowest objective (the QP is strictly convex)."""
    P, q = np.asarray(problem.P), np.asarray(problem.q)
    lb, ub = np.asarray(problem.lb), np.asarray(problem.ub)
    best: tuple[float, FloatArray] | None = None
    for signs in itertools.product((-1, 0, 1), repeat=len(q)):
        s = np.array(signs)
        fixed = s != 0
        u = np.where(s < 0, lb, np.where(s > 0, ub, 0.0))
        if np.all(np.isfinite(u[fixed])):
            free = ~fixed
            if free.any():
                u[free] = np.linalg.solve(P[np.ix_(free, free)],
                                          -(q[free] + P[np.ix_(free, fixed)] @ u[fixed]))
            if np.all(u >= lb - 1e-12) and np.all(u <= ub + 1e-12):
                value = float(0.5 * u @ P @ u + q @ u)
                if best is None or value < best[0]:
                    best = (value, u)
    assert best is not None
    return best[1]


def _fake_backend(monkeypatch: pytest.MonkeyPatch, x: Any, z_box: Any = None,
                  found: bool = True, extras: dict[str, Any] | None = None) -> None:
    """Replace the backend by one that returns a given answer (as another QP solver might)."""

    def solve(problem: qpsolvers.Problem, solver: str, **options: Any) -> qpsolvers.Solution:
        sol = qpsolvers.Solution(problem)
        sol.found, sol.x = found, None if x is None else np.asarray(x, dtype=np.float64)
        sol.z_box = None if z_box is None else np.asarray(z_box, dtype=np.float64)
        sol.extras = {} if extras is None else extras
        return sol

    monkeypatch.setattr(qpsolvers, "solve_problem", solve)


def test_brute_force_reference_has_a_mixed_active_set() -> None:
    problem, _, u_id = _coupled_problem()
    ref = _brute_force(problem)
    assert ref[0] == pytest.approx(-1.673, abs=1e-3)  # free, and not the clipped 1.0
    assert ref[1] == LB3[1] and ref[2] == UB3[2]
    assert np.max(np.abs(np.clip(u_id, LB3, UB3) - ref)) > 2.0
    sol = solve_id_qp(problem)
    np.testing.assert_allclose(sol.u, ref, rtol=0, atol=1e-12)  # refined: exact to round-off
    assert sol.active_set == (1, 2) and sol.refined


def test_fallback_returns_osqps_answer_on_the_box(monkeypatch: pytest.MonkeyPatch) -> None:
    """Refinement failing: OSQP's answer with its settings (eps 1e-10: 1e-8 from the brute-force
    optimum; OSQP's defaults miss it by ~1e-5), solved on the box (the clipped unconstrained
    optimum is 2 away), the active set read off it."""
    problem, _, _ = _coupled_problem()
    ref = _brute_force(problem)
    monkeypatch.setattr(id_qp, "refine_box_qp", lambda *args: None)
    sol = solve_id_qp(problem)
    assert not sol.refined
    np.testing.assert_allclose(sol.u, ref, rtol=0, atol=1e-8)
    assert np.all(sol.u >= LB3) and np.all(sol.u <= UB3)
    np.testing.assert_array_equal(sol.active_lower, [False, True, False])
    np.testing.assert_array_equal(sol.active_upper, [False, False, True])


def test_fallback_active_set_thresholds(monkeypatch: pytest.MonkeyPatch) -> None:
    """``|u - bound| <= 1e-7 (1 + |bound|)`` marks a bound active, at and across the threshold
    (exact floats at bound 0: ``1e-7 * 1``); a fixed control (``lb = ub``) is lower only; an
    answer 1e-9 outside the box is clipped onto it (``M = I``, ``n = 0``)."""
    lb = np.array([-3.0, -3.0, 0.0, 2.0, -10.0, -10.0, -10.0, -10.0, -1.0, -10.0])
    ub = np.array([10.0, 10.0, 10.0, 2.0, 5.0, 5.0, 0.0, 10.0, 10.0, 1.0])
    x = np.array([-3.0 + 3.5e-7, -3.0 + 4.5e-7, 1e-7, 2.0, 5.0 - 5.5e-7, 5.0 - 6.5e-7, -1e-7,
                  0.0, -1.0 - 1e-9, 1.0 + 1e-9])
    problem = build_id_qp(np.eye(10), np.zeros(10), x, None, lb, ub)
    _fake_backend(monkeypatch, x, np.zeros(10))
    monkeypatch.setattr(id_qp, "refine_box_qp", lambda *args: None)
    sol = solve_id_qp(problem)
    np.testing.assert_array_equal(sol.u, np.clip(x, lb, ub))
    assert sol.u[8] == -1.0 and sol.u[9] == 1.0 and sol.primal_residual == 0.0
    np.testing.assert_array_equal(sol.active_lower, [1, 0, 1, 1, 0, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(sol.active_upper, [0, 0, 0, 0, 1, 0, 1, 0, 0, 1])
    assert not sol.refined


def test_refined_free_controls_are_clipped_onto_the_box(monkeypatch: pytest.MonkeyPatch) -> None:
    """The refinement accepts a free control up to ``1e-9 (1 + |bound|)`` past its bound; the
    solution is still inside ``[lb, ub]`` exactly (``qdd_des = +-(1 + 1e-10)``, ``M = I``)."""
    z = np.array([-1.0 - 1e-10, 1.0 + 1e-10])
    problem = build_id_qp(np.eye(2), np.zeros(2), z, None, -1.0, 1.0)
    x0 = np.array([-1.0 + 3e-9, 1.0 - 3e-9])  # OSQP-accurate, read as free
    lb, ub = np.full(2, -1.0), np.full(2, 1.0)
    raw = refine_box_qp(np.asarray(problem.P), problem.q, lb, ub, x0, np.zeros(2))
    assert raw is not None and raw[0][0] < -1.0 and raw[0][1] > 1.0  # past the bounds
    _fake_backend(monkeypatch, x0, np.zeros(2))
    sol = solve_id_qp(problem)
    assert sol.refined
    np.testing.assert_array_equal(sol.u, [-1.0, 1.0])
    assert sol.primal_residual == 0.0


@pytest.mark.parametrize("z_box", [None, np.zeros(0)])
def test_backend_without_box_multipliers(monkeypatch: pytest.MonkeyPatch, z_box: Any) -> None:
    """A backend answer without (or with wrongly sized) box multipliers: the refinement starts
    from ``z = 0`` and still reaches the brute-force optimum (1e-12)."""
    problem, _, _ = _coupled_problem()
    ref = _brute_force(problem)
    _fake_backend(monkeypatch, np.clip(ref + 1e-3, LB3, UB3), z_box)
    sol = solve_id_qp(problem)
    assert sol.refined
    np.testing.assert_allclose(sol.u, ref, rtol=0, atol=1e-12)


NO_SOLUTION = ("QP solver 'osqp' found no solution of the inverse-dynamics QP (status: no "
               "solution); the problem is attached as .problem")


@pytest.mark.parametrize(("x", "found"), [([np.nan, 0.0], True), (None, False)])
def test_backend_answer_without_a_finite_solution(monkeypatch: pytest.MonkeyPatch, x: Any,
                                                  found: bool) -> None:
    problem = build_id_qp(np.eye(2), np.zeros(2), np.ones(2), None, -5.0, 5.0)
    _fake_backend(monkeypatch, x, found=found)
    with pytest.raises(IdQpError, match=full(NO_SOLUTION)) as info:
        solve_id_qp(problem)
    assert info.value.cause == "solver_failed" and info.value.problem is problem


def test_edited_problem_without_bounds_is_computed_torque() -> None:
    """``lb``, ``ub`` set to ``None`` after building: unbounded, so the optimum is computed
    torque ``M qdd_des + n`` (eq. (5.1); 1e-9 relative); one side ``None``: that side free."""
    problem, _, u_id = _coupled_problem()
    problem.lb, problem.ub = None, None
    sol = solve_id_qp(problem)
    np.testing.assert_allclose(sol.u, u_id, rtol=1e-9, atol=0)
    assert sol.active_set == ()
    problem, _, u_id = _coupled_problem()
    problem.lb = None
    problem.ub = np.full(3, 100.0)
    np.testing.assert_allclose(solve_id_qp(problem).u, u_id, rtol=1e-9, atol=0)
    problem, _, u_id = _coupled_problem()
    problem.lb, problem.ub = np.full(3, -100.0), None
    np.testing.assert_allclose(solve_id_qp(problem).u, u_id, rtol=1e-9, atol=0)


def test_sparse_hessian_of_an_edited_problem() -> None:
    problem, _, _ = _coupled_problem()
    dense = solve_id_qp(problem).u
    problem.P = sp.csc_matrix(problem.P)
    np.testing.assert_allclose(solve_id_qp(problem).u, dense, rtol=0, atol=1e-12)


def test_data_limit_at_equality_and_its_message() -> None:
    """``|q| = 2 |qdd_des| = 1e20`` (exact in floats) is accepted, just above refused; the
    message names the largest linear term (0 when only ``P`` overflows: ``S = 1e200``, with no
    numpy notice first)."""
    problem = build_id_qp(np.eye(1), np.zeros(1), [5e19], None, -1.0, 1.0)
    assert abs(problem.q[0]) == id_qp.QP_DATA_LIMIT
    tail = (": qdd_des, n or the weights are too large to solve in double precision; scale them "
            "down")
    with pytest.raises(ConfigError, match=full(
            "the inverse-dynamics QP's data exceed 1e+20 (largest linear term 1e+20)" + tail)):
        build_id_qp(np.eye(1), np.zeros(1), [5.0000001e19], None, -1.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # P's overflow warned before session 10; now refused quietly
        with pytest.raises(ConfigError, match=full(
                "the inverse-dynamics QP's data exceed 1e+20 (largest linear term 0)" + tail)):
            build_id_qp(np.eye(1), np.zeros(1), [0.0], [[1e200]], -1.0, 1.0)


@pytest.mark.parametrize(("S", "qdd", "largest"), [
    (None, [1e308], "inf"),  # -2 * 1e308 overflows
    ([[1.0], [-1.0]], [1e308, 1e308], "nan"),  # -2e308 + 2e308: inf - inf
])
def test_overflowing_linear_term_raises_without_numpy_notices(S: Any, qdd: list[float],
                                                               largest: str) -> None:
    nq = len(qdd)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow/invalid RuntimeWarning would surface here
        with pytest.raises(ConfigError, match=rf"\(largest linear term {largest}\)"):
            build_id_qp(np.eye(nq), np.zeros(nq), qdd, S, -1.0, 1.0)


def test_reversed_infinite_upper_bound_message() -> None:
    message = ("u_min must be < +inf and u_max > -inf (use -inf / +inf for an unbounded torque, "
               "not the other way round), got u_min=[-inf], u_max=[-inf]")
    with pytest.raises(BoundsError, match=full(message)):
        build_id_qp(np.eye(1), np.zeros(1), [1.0], None, None, -np.inf)


def test_actuation_without_columns_is_refused() -> None:
    """Defect (session 10): ``S`` of shape (2, 0) was accepted by build_id_qp (OSQP then raised
    and printed "n must be positive") and raised numpy's ValueError in
    inverse_dynamics_torque."""
    message = "S must have at least one column (one per control), got shape (2, 0)"
    with pytest.raises(ConfigError, match=full(message)):
        build_id_qp(np.eye(2), np.zeros(2), np.zeros(2), np.zeros((2, 0)), None, None)
    with pytest.raises(ConfigError, match=full(message)):
        inverse_dynamics_torque(np.eye(2), np.zeros(2), np.zeros(2), np.zeros((2, 0)))
