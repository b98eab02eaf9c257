"""VIP's I-projection objective (Sec. 10.4.2, eq. (10.4)) against a discrete KL written out with
scipy's Gaussian density, its invariances, the step of the log parameters and the non-positive-
definite case (the survivors of the mutation run, docs/mutation/learn_policy_search.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal
from vip_problems import random_projection_problem

from ocskills.core.exceptions import SolverError
from ocskills.learn.policy_search.contextual import (
    ProjectionParams,
    ProjectionProblem,
    iprojection_objective,
    minimize_iprojection,
    model_gaussian,
)
from ocskills.learn.policy_search.contextual.vip_objective import _solve


def _problem(seed: int, b: int = 2, n: int = 20, d: int = 3, j: int = 1
             ) -> tuple[ProjectionProblem, ProjectionParams]:
    return random_projection_problem(seed, b, n, d, j, log_scale=2.0)


@pytest.mark.parametrize("seed", [0, 1])
def test_objective_is_the_discrete_kl_of_the_normalized_densities(seed: int) -> None:
    # KL = sum_i qhat_i log(qhat_i / phat_i), qhat from scipy's N(z_i | mu, Sigma), phat from
    # exp(ell_i): two implementations of eq. (10.4) (seeds 0, 1; round-off 1e-10)
    problem, params = _problem(seed)
    model = model_gaussian(problem, params)
    kl, _ = iprojection_objective(problem, params, gradient=False)
    for b in range(2):
        log_q = multivariate_normal(model.mean[b], model.covariance[b]).logpdf(problem.samples)
        q = np.exp(log_q - log_q.max())
        q /= q.sum()
        p = np.exp(problem.log_target[b] - problem.log_target[b].max())
        p /= p.sum()
        np.testing.assert_allclose(kl[b], np.sum(q * np.log(q / p)), rtol=0, atol=1e-10)
    assert np.all(kl > 0)


def test_objective_is_invariant_to_a_shift_of_each_log_target() -> None:
    # p_R is normalized per situation: ell -> ell - 1000 in one row changes nothing (1e-10)
    problem, params = _problem(2)
    shifted = problem._replace(log_target=problem.log_target - np.array([[0.0], [1000.0]]))
    a, ga = iprojection_objective(problem, params)
    b, gb = iprojection_objective(shifted, params)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-10)
    for x, y in zip(ga, gb, strict=True):
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-10)


def test_step_moves_every_field_by_its_own_row_step() -> None:
    _, p = _problem(3)
    _, d = _problem(4)
    eta = np.array([0.5, 2.0])
    out = p.step(d, eta)
    for name in ProjectionParams._fields:
        x, dx = getattr(p, name), getattr(d, name)
        e = eta if x.ndim == 1 else eta[:, None]
        np.testing.assert_allclose(getattr(out, name), x + e * dx, rtol=0, atol=1e-15,
                                   err_msg=name)


def test_a_covariance_that_is_not_positive_definite() -> None:
    # a negative-definite prior covariance with a large alpha: Sigma is not positive definite;
    # the value is NaN, the gradient refused
    problem, params = _problem(5)
    problem = problem._replace(prior_covariances=-10.0 * np.broadcast_to(
        np.eye(3), problem.prior_covariances.shape))
    params = params._replace(log_alpha=np.full(2, 30.0), log_c=np.zeros((2, 1)),
                             log_k=np.full(2, -30.0))
    value, _ = iprojection_objective(problem, params, gradient=False)
    assert np.all(np.isnan(value))
    with pytest.raises(SolverError, match=r"^VIP's I-projection objective is not finite \(a "
                                          r"covariance is not positive definite\)$"):
        iprojection_objective(problem, params)


def test_gradient_fields_are_float_arrays_of_the_parameter_shapes() -> None:
    problem, params = _problem(6)
    for learn in (True, False):
        _, grad = iprojection_objective(problem, params, learn_sigma2=learn)
        for g, p in zip(grad, params, strict=True):
            assert g.dtype == np.float64 and g.shape == p.shape


def test_model_covariance_is_the_weighted_ml_one_plus_the_ridge() -> None:
    # alpha = 0: Sigma = S = sum_i vbar_i (z_i - m)(z_i - m)^T + eps I (eps = 1e-3, seed 7,
    # round-off 1e-12)
    problem, params = _problem(7)
    problem = problem._replace(ridge=1e-3)
    params = params._replace(log_alpha=np.full(2, -np.inf))
    model = model_gaussian(problem, params)
    for b in range(2):
        v = np.exp(params.log_v[b])
        ref = np.cov(problem.samples.T, aweights=v, bias=True) + 1e-3 * np.eye(3)
        np.testing.assert_allclose(model.covariance[b], ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.ml_cov_inv[b], np.linalg.inv(ref), rtol=1e-10)


def test_batched_solve_of_vectors_and_matrices() -> None:
    rng = np.random.default_rng(8)
    a = rng.normal(size=(2, 3, 3)) + 3.0 * np.eye(3)
    vec, mat = rng.normal(size=(2, 3)), rng.normal(size=(2, 3, 4))
    for b in range(2):  # round-off 1e-12
        np.testing.assert_allclose(_solve(a, vec)[b], np.linalg.solve(a[b], vec[b]), atol=1e-12)
        np.testing.assert_allclose(_solve(a, mat)[b], np.linalg.solve(a[b], mat[b]), atol=1e-12)
    assert _solve(a, mat).dtype == np.float64 and _solve(a, vec).shape == (2, 3)


_FACTORS = (4.0, 1.0, 0.25, 1.0 / 16, 1.0 / 64, 1.0 / 256)


def _clip(p: ProjectionParams) -> ProjectionParams:
    return ProjectionParams(*(np.clip(a, -60.0, 60.0) for a in p))


def _reference_descent(problem: ProjectionProblem, start: ProjectionParams, n_steps: int,
                       learn_sigma2: bool) -> tuple[ProjectionParams, float]:
    """minimize_iprojection's line search for one situation, written as a plain loop."""
    p = _clip(start.normalized())
    value, grad = iprojection_objective(problem, p, learn_sigma2=learn_sigma2)
    delta = 1.0
    for _ in range(n_steps):
        gmax = max(float(np.max(np.abs(g))) if g.size else 0.0 for g in grad)
        if gmax == 0.0:
            break
        direction = ProjectionParams(*(-g for g in grad))
        trials = [_clip(p.step(direction, np.array([delta * f / gmax]))) for f in _FACTORS]
        values = [float(iprojection_objective(problem, t, gradient=False)[0][0]) for t in trials]
        values = [v if np.isfinite(v) else np.inf for v in values]
        best = int(np.argmin(values))
        if values[best] < value[0]:
            p, delta = trials[best].normalized(), delta * _FACTORS[best]
        else:
            delta /= 16.0
        value, grad = iprojection_objective(problem, p, learn_sigma2=learn_sigma2)
    return p, float(value[0])


@pytest.mark.parametrize("learn_sigma2", [True, False])
def test_descent_is_the_line_search_of_each_situation(learn_sigma2: bool) -> None:
    # the batched descent against the loop per situation (seed 9, 6 steps, round-off 1e-9)
    problem, params = _problem(9, b=3, n=15)
    out, value = minimize_iprojection(problem, params, 6, learn_sigma2=learn_sigma2)
    for b in range(3):
        row = ProjectionProblem(problem.samples, problem.log_target[b:b + 1],
                                problem.prior_mean[b:b + 1], problem.prior_precision,
                                problem.prior_covariances[b:b + 1], problem.ridge)
        ref, ref_value = _reference_descent(row, params.take(np.array([b])), 6, learn_sigma2)
        np.testing.assert_allclose(value[b], ref_value, rtol=0, atol=1e-9)
        for name in ProjectionParams._fields:
            np.testing.assert_allclose(getattr(out, name)[b], getattr(ref, name)[0], rtol=0,
                                       atol=1e-9, err_msg=name)
    start = iprojection_objective(problem, params.normalized(), gradient=False)[0]
    assert np.all(value < start)
    if learn_sigma2:  # the default
        np.testing.assert_array_equal(minimize_iprojection(problem, params, 6)[1], value)
    else:
        np.testing.assert_allclose(out.log_sigma2, np.clip(params.log_sigma2, -60, 60),
                                   rtol=0, atol=1e-12)


def test_descent_starts_from_the_log_bounds() -> None:
    # log coordinates are clipped to [-60, 60] before the descent: a start at log k = 80 is
    # the start at 60 (seed 9; the same arithmetic, round-off 1e-12)
    problem, params = _problem(9, b=3, n=15)
    high = minimize_iprojection(problem, params._replace(log_k=np.array([80.0, 0.0, 0.0])), 2)
    at = minimize_iprojection(problem, params._replace(log_k=np.array([60.0, 0.0, 0.0])), 2)
    np.testing.assert_allclose(high[1], at[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(high[0].log_k, at[0].log_k, rtol=0, atol=1e-12)


def test_descent_on_one_sample_stops_at_its_start() -> None:
    # N = 1: qhat = 1 whatever the parameters, the gradient is exactly zero and the descent
    # returns its (normalized) start and value
    problem, params = _problem(10, b=2, n=1)
    out, value = minimize_iprojection(problem, params, 5)
    start = params.normalized()
    np.testing.assert_array_equal(iprojection_objective(problem, start)[1].log_v, 0.0)
    for name in ProjectionParams._fields:
        np.testing.assert_allclose(getattr(out, name), getattr(start, name), rtol=0, atol=1e-15)
    np.testing.assert_allclose(value, iprojection_objective(problem, start, gradient=False)[0],
                               rtol=0, atol=1e-15)
