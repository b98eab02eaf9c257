"""The iLQG line search and regularization schedule against their rules, step by step.

Written against the surviving mutants of ``make mutation`` on ``control/ilqg``
(``docs/mutation/control_ilqg_qp.md``): with the default ``z_min = 0`` any positive expected
improvement accepts the first decreasing step, so the ratio ``z = (J - J_new) /
(-alpha dV_0 - alpha^2 dV_1)`` itself was never checked. Here it is, against a transcription
of the rule on the rollouts of every step size, and so are the noise penalty, the zero step
and the number of rollouts of each batching.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control import OptimalControlProblem, solve
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.dynamics.linear_dynamics import LinearDynamics, random_lq_problem
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.backward import backward_pass
from ocskills.control.ilqg.driver import (
    ILQGOptions,
    _line_search,
    _take_step,
    lower_regularization,
)
from ocskills.control.ilqg.forward import forward_pass, rollout_open_loop
from ocskills.control.ilqg.recursion import BackwardPass
from ocskills.control.info import PhaseTimer
from ocskills.core.types import FloatArray

INF2 = np.full(2, np.inf)


#: dynamics, cost, nominal states and controls, their cost, the backward pass there
Setting = tuple[LinearDynamics, QuadraticCost, FloatArray, FloatArray, float, BackwardPass]


def _setting(weight: float) -> Setting:
    """Random LQ problem (seed 5, T = 20), its cost times ``weight``, at a random nominal."""
    dyn, base, x0 = random_lq_problem(5, unstable=True)
    cost = QuadraticCost(weight * base.Q, weight * base.R, base.horizon, base.x_ref, base.u_ref)
    U = np.random.default_rng(5).standard_normal((cost.horizon, 2))
    X = rollout_open_loop(dyn, x0, U)
    A, B, _ = linearize_trajectory(dyn, X, U)
    bp = backward_pass(A, B, cost.quadratize(X, U), U)
    return dyn, cost, X, U, cost.total(X, U), bp


def _first_accepted(dyn: LinearDynamics, cost: QuadraticCost, X: FloatArray, U: FloatArray,
                    J_old: float, bp: BackwardPass, z_min: float,
                    ) -> tuple[float, float, list[float]]:
    """The rule written out: the first ``alpha`` whose ratio ``z`` exceeds ``z_min``."""
    zs = []
    for alpha in ILQGOptions().alphas:
        Xn, Un = forward_pass(dyn, X, U, bp.k, bp.K, np.array([alpha]), -INF2, INF2)
        J = cost.total(Xn[0], Un[0])
        expected = -alpha * bp.dV[0] - alpha**2 * bp.dV[1]
        zs.append((J_old - J) / expected)
        if zs[-1] > z_min:
            return alpha, J, zs
    return np.nan, np.nan, zs


@pytest.mark.parametrize("parallel", [True, False])
def test_the_ratio_of_actual_to_expected_improvement_decides(parallel: bool) -> None:
    """With ``dV_1`` halved the ratio is (2 - a) / (2 - a / 2) < 1 (LQ: the model is exact);
    ``z_min = 0.8`` accepts ``alpha = 10^-0.3``, not the full step (seed 5, J exact)."""
    dyn, cost, X, U, J_old, bp = _setting(1e-5)
    half = bp._replace(dV=np.array([bp.dV[0], 0.5 * bp.dV[1]]))
    assert 0.0 < -(half.dV[0] + half.dV[1]) < 1.0  # expected improvement below 1 (scale)
    opts = ILQGOptions(z_min=0.8, parallel_line_search=parallel)
    alpha, J, zs = _first_accepted(dyn, cost, X, U, J_old, half, 0.8)
    assert alpha == ILQGOptions().alphas[1]  # alpha = 10^-0.3
    np.testing.assert_allclose(zs[:2], [1.0 / 1.5, (2 - alpha) / (2 - alpha / 2)], rtol=1e-6)
    found = _line_search(dyn, cost, X, U, J_old, half, -INF2, INF2, opts, PhaseTimer())
    assert found is not None and found[3] == alpha and found[2] == J
    # every ratio is below 1: z_min = 1 accepts nothing
    assert _line_search(dyn, cost, X, U, J_old, half, -INF2, INF2,
                        ILQGOptions(z_min=1.0), PhaseTimer()) is None


def test_a_zero_step_is_judged_by_the_sign_of_the_change() -> None:
    """``k = K = 0``, ``dV = 0``: the change is exactly 0, accepted only if ``z_min < 0``."""
    dyn, cost, X, U, J_old, bp = _setting(1.0)
    zero = bp._replace(k=np.zeros_like(bp.k), K=np.zeros_like(bp.K), dV=np.zeros(2))
    serial = ILQGOptions(z_min=-0.5, parallel_line_search=False)  # the rollout of X itself
    found = _line_search(dyn, cost, X, U, J_old, zero, -INF2, INF2,
                         serial, PhaseTimer())
    assert found is not None and found[3] == 1.0 and found[2] == J_old
    np.testing.assert_array_equal(found[1], U)
    assert _line_search(dyn, cost, X, U, J_old, zero, -INF2, INF2,
                        ILQGOptions(parallel_line_search=False), PhaseTimer()) is None


def test_the_accepted_cost_includes_the_noise_penalty() -> None:
    """``J_new = J(X, U) + 1/2 sum_t w_t . u_t^2`` of the accepted rollout (1e-14 relative)."""
    dyn, cost, X, U, J_old, bp = _setting(1.0)
    w = np.random.default_rng(6).uniform(0.5, 2.0, bp.k.shape)
    noisy = bp._replace(noise_weights=w)
    found = _line_search(dyn, cost, X, U, J_old + 1e6, noisy, -INF2, INF2,
                         ILQGOptions(z_min=-1e9), PhaseTimer())
    assert found is not None and found[3] == 1.0
    Xn, Un, J, _ = found
    assert np.all(np.abs(Un) > 0.01) and np.any(np.abs(Un) > 1.5)  # u^2 differs from 2 u, u^3
    assert J == pytest.approx(cost.total(Xn, Un) + 0.5 * np.sum(w * Un**2), rel=1e-14)


def test_parallel_line_search_rolls_out_every_step_size_at_once() -> None:
    """Protocol dynamics: one rollout per line search in parallel, one per step size tried
    serially (the forward phase also counts the initial rollout); the same plan."""
    dyn, cost, x0 = random_lq_problem(2, unstable=True)
    problem = OptimalControlProblem(dyn, cost, x0, u_bounds=(-0.3, 0.3))
    alphas = ILQGOptions().alphas
    par = solve(problem, ILQGOptions(compiled=False))
    ser = solve(problem, ILQGOptions(compiled=False, parallel_line_search=False))
    assert par.info.alpha_history == ser.info.alpha_history or np.array_equal(
        par.info.alpha_history, ser.info.alpha_history, equal_nan=True)
    tried = [len(alphas) if np.isnan(a) else alphas.index(a) + 1
             for a in ser.info.alpha_history]
    assert max(tried) > 1  # some iteration backtracked or was rejected
    assert par.info.calls.forward == 1 + len(par.info.alpha_history)
    assert ser.info.calls.forward == 1 + sum(tried)


def test_lowering_twice_divides_delta_by_the_factor_again() -> None:
    """``delta <- min(delta / f, 1 / f)`` from ``delta = 1 / f`` gives ``1 / f^2`` (exact)."""
    opts = ILQGOptions(mu_factor=2.0)
    assert lower_regularization(1e-3, 0.5, opts) == (1e-3 * 0.25, 0.25)
    assert lower_regularization(1e-3, 4.0, opts) == (1e-3 * 0.5, 0.5)


def test_a_rejected_step_raises_mu_and_overflows_only_beyond_mu_max() -> None:
    """No step found: ``alpha = NaN``, ``mu`` raised (Tassa's schedule, f = 1.6); the stop
    reason is ``regularization_overflow`` only once ``mu > mu_max`` (exact)."""
    _, cost, X, U, J, _ = _setting(1.0)
    opts = ILQGOptions(mu_max=1.6)  # raising mu = 1 with delta = 1 lands exactly on mu_max
    out = _take_step(cost, None, X, U, J, J, 1.0, 1.0, opts)
    assert out[0] is X and out[2] == J and np.isnan(out[3])
    assert out[4:] == (1.6, 1.6, None)
    assert _take_step(cost, None, X, U, J, J, 1e-3, 1.0, opts)[4:] == (1.6e-3, 1.6, None)
    assert _take_step(cost, None, X, U, J, J, 1.01, 1.0, opts)[6] == "regularization_overflow"


def test_an_accepted_step_stops_on_a_small_relative_improvement() -> None:
    """``J_old - J_new < tol_fun |J_old|`` (strictly) stops; the plan's cost is the
    deterministic one, ``mu`` is lowered (exact; powers of two)."""
    _, cost, X, U, J, _ = _setting(1.0)
    opts = ILQGOptions(tol_fun=0.25, mu_factor=2.0)
    found = (X, U, 3.0, 0.5)
    Xn, Un, Jn, alpha, mu, dmu, stop = _take_step(cost, found, X, U, J, 4.0, 1e-3, 1.0, opts)
    assert Xn is X and Un is U and Jn == J and alpha == 0.5  # J = cost.total(X, U)
    assert (mu, dmu) == (1e-3 * 0.5, 0.5)
    assert stop is None  # improvement 1 = tol_fun |J_old|: not below it
    assert _take_step(cost, (X, U, 3.5, 1.0), X, U, J, 4.0, 0.0, 1.0, opts)[6] == \
        "relative_improvement"  # improvement 0.5 < 1
