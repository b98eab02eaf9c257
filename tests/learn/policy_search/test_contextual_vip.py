"""VIP (Algorithm 3): the I-projection objective and its gradient, the reward transformation,
the clamped Gaussian, and the recovery of a known linear context -> parameter map."""

from __future__ import annotations

import numpy as np
import pytest
from vip_problems import random_projection_problem

from ocskills.core.exceptions import ConfigError, NonFiniteCostError, ShapeError
from ocskills.learn.policy_search import VIP, BoxSpace, VIPSettings, optimize_contextual
from ocskills.learn.policy_search.contextual import (
    ProjectionParams,
    ProjectionProblem,
    VIPPolicy,
    condition_gaussian,
    cost_baseline,
    floor_log_target,
    iprojection_objective,
    minimize_iprojection,
    model_gaussian,
    soften,
    vip_estimate,
)

# linear-Gaussian toy: C(s, w) = 10 |w - (M s + b)|^2, s ~ U[-1, 1]^2; the optimum w = M s + b
M = np.array([[0.5, -0.3], [0.2, 0.4]])
B = np.array([0.1, -0.2])
SPACE = BoxSpace.uniform(2, -2.0, 2.0)
CONTEXTS = BoxSpace.uniform(2, -1.0, 1.0)


def toy_cost(contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
    return 10.0 * np.sum((params - (contexts @ M.T + B)) ** 2, axis=1)


def toy_contexts(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (n, 2))


def _problem(seed: int, b: int = 3, n: int = 25, d: int = 4, j: int = 2
             ) -> tuple[ProjectionProblem, ProjectionParams]:
    return random_projection_problem(seed, b, n, d, j, log_scale=3.0)


# -- the I-projection objective ------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1])
def test_iprojection_gradient_matches_central_differences(seed: int) -> None:
    problem, params = _problem(seed)
    _, grad = iprojection_objective(problem, params)
    assert grad is not None
    h = 1e-6
    for name in ProjectionParams._fields:
        arr = getattr(params, name)
        num = np.zeros_like(arr)
        for idx in np.ndindex(arr.shape):
            up, down = arr.copy(), arr.copy()
            up[idx] += h
            down[idx] -= h
            fu = iprojection_objective(problem, params._replace(**{name: up}), gradient=False)[0]
            fd = iprojection_objective(problem, params._replace(**{name: down}),
                                       gradient=False)[0]
            num[idx] = (fu[idx[0]] - fd[idx[0]]) / (2 * h)
        # central differences are accurate to ~1e-9 here (h^2 terms and round-off / h)
        np.testing.assert_allclose(getattr(grad, name), num, atol=1e-7, err_msg=name)
        assert np.max(np.abs(num)) > 1e-3  # every block of the gradient is exercised


def test_fixed_diagonal_variant_has_no_sigma2_gradient() -> None:
    problem, params = _problem(2)
    _, full = iprojection_objective(problem, params)
    _, fixed = iprojection_objective(problem, params, learn_sigma2=False)
    assert full is not None and fixed is not None
    assert np.max(np.abs(full.log_sigma2)) > 1e-3
    np.testing.assert_array_equal(fixed.log_sigma2, 0.0)
    np.testing.assert_array_equal(fixed.log_v, full.log_v)


def test_normalizing_the_weights_leaves_the_model_unchanged() -> None:
    problem, params = _problem(3)
    a = model_gaussian(problem, params)
    b = model_gaussian(problem, params.normalized())
    np.testing.assert_allclose(b.mean, a.mean, atol=1e-12)
    np.testing.assert_allclose(b.covariance, a.covariance, atol=1e-12)
    assert np.allclose(params.normalized().log_v.max(axis=1), 0.0)


def test_model_is_weighted_ml_with_clamped_state_mean() -> None:
    rng = np.random.default_rng(4)
    z = rng.uniform(size=(40, 3))
    v = rng.uniform(0.1, 1.0, 40)
    s_t = np.array([[0.3]])
    problem = ProjectionProblem(z, np.zeros((1, 40)), np.array([[0.3, 0.5, 0.5]]),
                                np.array([1e8, 1e-8, 1e-8]), np.zeros((1, 0, 3, 3)), 0.0)
    params = ProjectionParams(np.log(v)[None], np.array([-np.inf]), np.zeros(1),
                              np.zeros((1, 3)), np.zeros((1, 0)))
    g = model_gaussian(problem, params)
    # alpha = 0: Sigma is the weighted ML covariance (round-off, 1e-12)
    ref = np.cov(z.T, aweights=v, bias=True)
    np.testing.assert_allclose(g.covariance[0], ref, atol=1e-12)
    # the sharp prior clamps the state mean at s_t (prior variance 1e-8: error ~1e-7), and the
    # parameter part follows the state through the regression: mu_w = m_w + S_ws / S_ss (s_t - m_s)
    m = np.average(z, axis=0, weights=v)
    assert abs(g.mean[0, 0] - 0.3) < 1e-5
    np.testing.assert_allclose(g.mean[0, 1:], m[1:] + ref[1:, 0] / ref[0, 0] * (0.3 - m[0]),
                               atol=1e-5)
    cond = condition_gaussian(g.mean, g.covariance, s_t)
    np.testing.assert_allclose(cond.covariance[0], ref[1:, 1:] - np.outer(ref[1:, 0], ref[0, 1:])
                               / ref[0, 0], atol=1e-12)


def test_descent_lowers_the_objective() -> None:
    problem, params = _problem(5)
    start = iprojection_objective(problem, params.normalized(), gradient=False)[0]
    _, end = minimize_iprojection(problem, params, 10)
    assert np.all(end < start - 1e-3)


# -- reward transformation -----------------------------------------------------------------
def test_cost_baseline_is_the_conditional_mean_of_linear_costs() -> None:
    rng = np.random.default_rng(6)
    s = rng.uniform(size=(50, 2))
    noise = rng.normal(size=50)
    costs = 3.0 + s @ np.array([2.0, -1.0]) + 0.5 * noise
    log_v = np.zeros((1, 50))
    baseline, rho = cost_baseline(s, costs, log_v)
    # the weighted least-squares fit of C on [1, s] and the residual standard deviation (1e-6)
    phi = np.hstack([np.ones((50, 1)), s])
    coef = np.linalg.lstsq(phi, costs, rcond=None)[0]
    np.testing.assert_allclose(baseline[0], phi @ coef, atol=1e-6)
    np.testing.assert_allclose(rho[0], np.std(costs - phi @ coef), rtol=1e-6)


def test_soften_reaches_n_act_with_the_largest_power() -> None:
    log_p = np.array([[0.0, -5.0, -8.0, -20.0, -30.0, -40.0]])
    out, power = soften(log_p, 3.0)
    ratio = np.exp(out - out.max()).sum()
    assert ratio >= 3.0
    assert np.exp((power / 0.9) * (log_p - log_p.max())).sum() < 3.0  # one step less is short
    with pytest.raises(ConfigError, match="n_act = 7 exceeds the 6 samples"):
        soften(log_p, 7)


def test_penalty_floor() -> None:
    log_p = np.array([[-1.0, -50.0, 2.0]])
    np.testing.assert_array_equal(floor_log_target(log_p, 10.0), [[-1.0, -10.0, 2.0]])
    np.testing.assert_array_equal(floor_log_target(log_p, 10.0, "max"), [[-3.0, -10.0, 0.0]])
    with pytest.raises(ConfigError, match="penalty_reference must be"):
        floor_log_target(log_p, 10.0, "mean")  # type: ignore[arg-type]


# -- learning on the linear-Gaussian toy ---------------------------------------------------
@pytest.mark.parametrize("projection", ["i", "m"])
def test_vip_recovers_a_linear_context_map(projection: str) -> None:
    settings = VIPSettings(projection=projection, n_iterations=5)  # type: ignore[arg-type]
    search = VIP(SPACE, 2, context_space=CONTEXTS, settings=settings, n_history=150, seed=0)
    optimize_contextual(search, toy_cost, toy_contexts, n_episodes=200, seed=1)
    tests = toy_contexts(np.random.default_rng(5), 20)
    err = np.abs(search.mean(tests) - (tests @ M.T + B))
    # the box center is ~0.35 off on average; both projections get within 0.05 (seeded)
    assert err.mean() < 0.05


def test_vip_estimate_clamps_the_state_mean_at_each_situation() -> None:
    rng = np.random.default_rng(7)
    s = toy_contexts(rng, 300)
    w = SPACE.sample_uniform(rng, 300)
    z = np.hstack([CONTEXTS.to_unit(s), SPACE.to_unit(w)])
    s_t = np.array([[0.2, -0.4], [-0.6, 0.5]])
    est = vip_estimate(z, toy_cost(s, w), CONTEXTS.to_unit(s_t), VIPSettings())
    # prior variance 1e-6 against sample variances ~0.01-0.1: the state mean within 1e-3
    np.testing.assert_allclose(est.mean[:, :2], CONTEXTS.to_unit(s_t), atol=1e-3)
    assert est.objective.shape == (2, 10) and np.all(np.isfinite(est.objective))
    np.testing.assert_allclose(np.exp(est.log_v).max(axis=1), 1.0)


def test_equal_situations_share_one_estimate() -> None:
    # the policy solves each distinct situation once; the rows of a batch with repeated
    # contexts equal those of the distinct contexts solved apart (round-off tolerance 1e-12)
    rng = np.random.default_rng(8)
    s = toy_contexts(rng, 60)
    w = SPACE.sample_uniform(rng, 60)
    z = np.hstack([CONTEXTS.to_unit(s), SPACE.to_unit(w)])
    policy = VIPPolicy(z, toy_cost(s, w), SPACE, CONTEXTS, VIPSettings(n_iterations=3), 8)
    a, b = [[0.2, -0.4]], [[-0.6, 0.5]]
    both = policy.conditional(np.array(a + b + a + a))
    apart = [policy.conditional(np.array(x)) for x in (a, b)]
    for row, ref in zip((0, 1, 2, 3), (0, 1, 0, 0), strict=True):
        np.testing.assert_allclose(both.mean[row], apart[ref].mean[0], atol=1e-12)
        np.testing.assert_allclose(both.covariance[row], apart[ref].covariance[0], atol=1e-12)
    assert not np.allclose(apart[0].mean, apart[1].mean)


# -- bad input -------------------------------------------------------------------------------
def test_bad_input_is_rejected() -> None:
    search = VIP(SPACE, 2, context_space=CONTEXTS, seed=0)
    with pytest.raises(ShapeError, match="contexts"):
        search.ask(np.zeros((3, 3)))
    params = search.ask(np.zeros((3, 2)))
    with pytest.raises(NonFiniteCostError, match="nan"):
        search.tell(np.zeros((3, 2)), params, [1.0, np.nan, 2.0])
    with pytest.raises(ConfigError, match="all zero"):
        cost_baseline(np.zeros((4, 1)), np.ones(4), np.full((1, 4), -np.inf))
    policy = search.policy
    assert isinstance(policy, VIPPolicy)
    with pytest.raises(ShapeError, match="at least 8 samples"):
        policy.conditional(np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="projection must be"):
        VIPSettings(projection="x")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="context_space must be a BoxSpace of dimension 2"):
        VIP(SPACE, 2, context_space=BoxSpace.uniform(3, 0.0, 1.0))
