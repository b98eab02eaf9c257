"""Finite-horizon TV-LQR: argument checks, the one-step horizon, and what a plan carries.

Written against the surviving mutants of ``make mutation`` on ``control/lq`` (README,
Development): every check names the argument and the expected shape, so a message naming
another argument, or a check that no longer runs, fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.lq.riccati import (
    expected_cost,
    lq_model,
    riccati_backward,
    solve_lq,
    solve_tvlqr,
)
from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.core.types import FloatArray

T, NX, NU = 4, 2, 1


def _problem() -> tuple[FloatArray, FloatArray, FloatArray, QuadraticModel]:
    A = np.broadcast_to([[1.0, 0.1], [0.0, 1.0]], (T, NX, NX))
    B = np.broadcast_to([[0.0], [0.1]], (T, NX, NU))
    c = np.tile([0.01, -0.02], (T, 1))
    return A, B, c, lq_model(np.diag([1.0, 0.5]), [[0.2]], T, q=[0.3, -0.1], r=[0.1])


def _bad(model: QuadraticModel, field: str) -> QuadraticModel:
    """``model`` with ``field`` one entry too long along its last axis."""
    parts = {name: getattr(model, name) for name in ("value", "lx", "lu", "lxx", "luu", "lux")}
    arr = parts[field]
    parts[field] = np.concatenate([arr, arr[..., :1]], axis=-1)
    return QuadraticModel(**parts)


def test_horizon_of_one_step_is_the_closed_form() -> None:
    # T = 1: u* = argmin 1/2 u^T luu u + u^T (lu + B^T lxx_T (A x0 + c) + B^T lx_T) + ...,
    # i.e. Q_uu = luu_0 + B^T P_1 B, k = -Q_uu^-1 (lu_0 + B^T (P_1 c + lx_1)) (tolerance 1e-12)
    A, B, c, _ = _problem()
    model = lq_model(np.diag([1.0, 0.5]), [[0.2]], 1, q=[0.3, -0.1], r=[0.1])
    x0 = np.array([0.4, -0.2])
    plan = solve_tvlqr(A[:1], B[:1], c[:1], model, x0)
    P1, A0, B0 = model.lxx[1], A[0], B[0]
    Quu = model.luu[0] + B0.T @ P1 @ B0
    q_u = model.lu[0] + B0.T @ (P1 @ (A0 @ x0 + c[0]) + model.lx[1])
    np.testing.assert_allclose(plan.u[0], -np.linalg.solve(Quu, q_u), rtol=1e-12)
    assert plan.x.shape == (2, NX) and plan.K.shape == (1, NU, NX)


def test_an_empty_horizon_is_refused() -> None:
    model = lq_model(np.eye(NX), np.eye(NU), 1)
    with pytest.raises(ConfigError, match=r"^the horizon T \(A\.shape\[0\]\) must be at least 1$"):
        riccati_backward(np.zeros((0, NX, NX)), np.zeros((0, NX, NU)), None, model)


def test_dynamics_shapes_are_named() -> None:
    A, B, c, model = _problem()
    with pytest.raises(ShapeError,
                       match=r"^A must have shape \(any, any, any\), got shape \(2, 2\)"):
        riccati_backward(A[0], B, c, model)
    with pytest.raises(ShapeError, match=r"^A must have shape \(4, 2, 2\), got shape \(4, 2, 3\)"):
        riccati_backward(np.zeros((T, NX, 3)), B, c, model)
    with pytest.raises(ShapeError, match=r"^B must have shape \(4, 2, any\)"):
        riccati_backward(A, np.zeros((T, 3, NU)), c, model)
    with pytest.raises(ShapeError, match=r"^c must have shape \(4, 2\)"):
        riccati_backward(A, B, np.zeros((T, 3)), model)
    with pytest.raises(ShapeError, match=r"^X_nom must have shape \(5, 2\)"):
        riccati_backward(A, B, c, model, X_nom=np.zeros((T, NX)))
    with pytest.raises(ShapeError, match=r"^U_nom must have shape \(4, 1\)"):
        riccati_backward(A, B, c, model, U_nom=np.zeros((T, 2)))
    with pytest.raises(ShapeError, match=r"^x0 must have shape \(2,\)"):
        solve_tvlqr(A, B, c, model, np.zeros(3))


@pytest.mark.parametrize(("field", "expected"), [
    ("value", r"\(5,\)"), ("lx", r"\(5, 2\)"), ("lu", r"\(4, 1\)"), ("lxx", r"\(5, 2, 2\)"),
    ("luu", r"\(4, 1, 1\)"), ("lux", r"\(4, 1, 2\)")])
def test_model_shapes_are_named(field: str, expected: str) -> None:
    A, B, c, model = _problem()
    with pytest.raises(ShapeError, match=rf"^model\.{field} must have shape {expected}"):
        riccati_backward(A, B, c, _bad(model, field))


def test_solution_arrays_have_the_documented_shapes() -> None:
    A, B, c, model = _problem()
    sol = riccati_backward(A, B, c, model)
    assert sol.K.shape == (T, NU, NX) and sol.k.shape == (T, NU)
    assert sol.P.shape == (T + 1, NX, NX) and sol.p.shape == (T + 1, NX) and sol.s.shape == (T + 1,)
    x = np.array([0.3, 0.1])
    assert sol.value(x) == sol.value(x, 0)  # t defaults to the first step
    with pytest.raises(ShapeError, match=r"^x must have shape \(2,\), got shape \(3,\)"):
        sol.value(np.zeros(3))


def test_indefinite_quu_message_in_full() -> None:
    A, B, _, _ = _problem()
    model = lq_model(np.eye(NX), np.ones((T, 1, 1)), T)
    model.luu[2] = -1.0
    with pytest.raises(SolverError, match=(
            r"^Riccati backward pass: Q_uu at step t=2 is not positive definite \(smallest "
            r"eigenvalue -1(\.\d+)?\); l_uu \+ B\^T P B must be positive definite at every step$")):
        riccati_backward(A, np.zeros_like(B), None, model)


def test_expected_cost_arguments() -> None:
    A, B, c, model = _problem()
    sol = riccati_backward(A, B, c, model)
    x0 = np.array([0.4, -0.2])
    with pytest.raises(ShapeError, match=r"^W must have shape \(4, 2, 2\)"):
        expected_cost(sol, x0, np.zeros((3, 2, 2)))
    with pytest.raises(ShapeError, match=r"^x0_cov must have shape \(2, 2\)"):
        expected_cost(sol, x0, x0_cov=np.eye(3))
    msg = r"^control_cov needs the dynamics' B and the model's luu$"
    with pytest.raises(ConfigError, match=msg):
        expected_cost(sol, x0, control_cov=np.eye(1), B=B)  # luu missing
    with pytest.raises(ConfigError, match=msg):
        expected_cost(sol, x0, control_cov=np.eye(1), luu=model.luu)  # B missing
    with pytest.raises(ShapeError, match=r"^control_cov must have shape \(1, 1\)"):
        expected_cost(sol, x0, control_cov=np.eye(2), B=B, luu=model.luu)
    with pytest.raises(ShapeError, match=r"^B must have shape \(4, 2, 1\)"):
        expected_cost(sol, x0, control_cov=np.eye(1), B=B[:3], luu=model.luu)
    with pytest.raises(ShapeError, match=r"^luu must have shape \(4, 1, 1\)"):
        expected_cost(sol, x0, control_cov=np.eye(1), B=B, luu=model.luu[:3])


def test_plan_fields_and_solve_lq_forms() -> None:
    A, B, c, model = _problem()
    x0 = np.array([0.4, -0.2])
    plan = solve_tvlqr(A, B, c, model, x0)
    sol = riccati_backward(A, B, c, model)
    info = plan.info
    assert info.stop_reason == "solved" and info.expected_cost is None  # no noise given
    np.testing.assert_array_equal(info.P, sol.P)
    np.testing.assert_array_equal(info.p, sol.p)
    np.testing.assert_array_equal(info.s, sol.s)
    assert plan.cost_history == (plan.cost,) and plan.iterations == 1 and plan.converged
    np.testing.assert_array_equal(plan.u_low, [-np.inf])
    np.testing.assert_array_equal(plan.u_high, [np.inf])
    # (A, B) is c = 0; (A, B, c) passes c; noise reaches the expected cost (exactly the same
    # computation, so equal to the last bit)
    assert solve_lq((A, B), model, x0).cost == solve_tvlqr(A, B, None, model, x0).cost
    W, Su = 0.01 * np.eye(NX), 0.1 * np.eye(NU)
    noisy = solve_lq((A, B, c), model, x0, W=W, control_cov=Su)
    ref = solve_tvlqr(A, B, c, model, x0, W=W, control_cov=Su)
    assert noisy.cost == plan.cost and noisy.info.expected_cost == ref.info.expected_cost
    only_w = solve_tvlqr(A, B, c, model, x0, W=W).info.expected_cost
    only_u = solve_tvlqr(A, B, c, model, x0, control_cov=Su).info.expected_cost
    assert only_w is not None and only_u is not None and ref.info.expected_cost is not None
    # both noise terms are additive (tolerance 1e-12 relative)
    assert ref.info.expected_cost - plan.cost == pytest.approx(
        (only_w - plan.cost) + (only_u - plan.cost), rel=1e-12)
    for parts in ((A,), (A, B, c, c)):
        with pytest.raises(ConfigError, match=(
                rf"^dynamics_linearization must be \(A, B\) or \(A, B, c\), got {len(parts)} "
                "entries$")):
            solve_lq(parts, model, x0)
