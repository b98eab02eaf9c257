"""VIP's I-projection objective (Sec. 10.4.2, eq. (10.4)) against a discrete KL written out with
scipy's Gaussian density, its invariances, the step of the log parameters and the non-positive-
definite case (the survivors of the mutation run, docs/mutation/learn_policy_search.md)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from ocskills.core.exceptions import SolverError
from ocskills.learn.policy_search.contextual import (
    ProjectionParams,
    ProjectionProblem,
    iprojection_objective,
    model_gaussian,
)


def _problem(seed: int, b: int = 2, n: int = 20, d: int = 3, j: int = 1
             ) -> tuple[ProjectionProblem, ProjectionParams]:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(b, j, d, d))
    covs = a @ np.swapaxes(a, 2, 3) / d + 0.1 * np.eye(d)
    problem = ProjectionProblem(rng.uniform(size=(n, d)), np.maximum(2.0 * rng.normal(size=(b, n)),
                                                                     -10.0),
                                rng.uniform(size=(b, d)), np.array([1e4, 1e-3, 1e-3]), covs, 1e-9)
    params = ProjectionParams(rng.normal(size=(b, n)), rng.normal(size=b), rng.normal(size=b),
                              rng.normal(size=(b, d)), rng.normal(size=(b, j)))
    return problem, params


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
