"""CRKR, RWR and VIP in detail: closed forms on one or two samples, defaults, the options that
reach the fits, every message in full (the survivors of the mutation run, docs/mutation/)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.learn.policy_search import CRKR, RWR, VIP, BoxSpace, LinearGaussianPolicy, VIPSettings
from ocskills.learn.policy_search.contextual import (
    CRKRPolicy,
    ProjectionParams,
    ProjectionProblem,
    VIPPolicy,
    gaussian_kernel,
    model_gaussian,
    rwr_weights,
    target_log_probabilities,
    vip_estimate,
    weighted_linear_regression,
)
from ocskills.learn.policy_search.contextual.policy import context_features

SPACE = BoxSpace.uniform(2, -2.0, 2.0)
CONTEXTS = BoxSpace.uniform(2, -1.0, 1.0)


def _tell(search: CRKR, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray,
                                                                     np.ndarray]:
    s = rng.uniform(-1.0, 1.0, (n, 2))
    w = search.ask(s)
    c = rng.uniform(0.5, 2.0, n)
    search.tell(s, w, c)
    return s, w, c


# -- CRKR ------------------------------------------------------------------------------------
def test_crkr_without_samples_is_the_box_center_with_variance_one_plus_lambda() -> None:
    pol = CRKR(SPACE, 2, ridge=0.03, seed=0).policy
    assert isinstance(pol, CRKRPolicy)
    mean, var = pol.mean_and_variance(np.zeros((3, 2)))
    np.testing.assert_array_equal(mean, np.full((3, 2), 0.5))
    np.testing.assert_array_equal(var, np.full(3, 1.03))


def test_crkr_on_one_sample_is_its_closed_form() -> None:
    # N = 1: w_bar = 1/2 + k t / (1 + lambda c + 1e-10), sigma^2 = 1 + lambda - k^2 / (same);
    # the same arithmetic in another order (round-off, 1e-14)
    s0, t0, c0, lam, h = np.array([[0.2, 0.7]]), np.array([[0.3, -0.1]]), 2.0, 0.05, 0.4
    pol = CRKRPolicy(s0, t0, np.array([c0]), SPACE, None, h, lam)
    query = np.array([[0.5, 0.1], [0.2, 0.7]])
    k = np.exp(-np.sum((query - s0) ** 2, axis=1) / (2 * h**2))
    den = 1.0 + lam * c0 + 1e-10
    mean, var = pol.mean_and_variance(query)
    np.testing.assert_allclose(mean, 0.5 + k[:, None] * t0 / den, rtol=0, atol=1e-14)
    np.testing.assert_allclose(var, 1.0 + lam - k**2 / den, rtol=0, atol=1e-14)


def test_crkr_solves_with_the_cost_regularizer_and_the_jitter() -> None:
    # (K + lambda C + 1e-10 I) against numpy's solve on 6 samples (seed 1, round-off 1e-12)
    rng = np.random.default_rng(1)
    s, t, c = rng.uniform(size=(6, 2)), rng.uniform(size=(6, 2)) - 0.5, rng.uniform(1, 3, 6)
    pol = CRKRPolicy(s, t, c, SPACE, None, 0.1, 1e-3)
    q = rng.uniform(size=(4, 2))
    k = gaussian_kernel(q, s, 0.1)
    a = gaussian_kernel(s, s, 0.1) + 1e-3 * np.diag(c) + 1e-10 * np.eye(6)
    mean, var = pol.mean_and_variance(q)
    np.testing.assert_allclose(mean, 0.5 + k @ np.linalg.solve(a, t), rtol=0, atol=1e-9)
    np.testing.assert_allclose(var, 1.0 + 1e-3 - np.sum(k * np.linalg.solve(a, k.T).T, axis=1),
                               rtol=0, atol=1e-9)


def test_crkr_sample_is_the_mean_plus_its_std_times_the_generator_normals() -> None:
    rng = np.random.default_rng(2)
    pol = CRKRPolicy(rng.uniform(size=(5, 2)), rng.uniform(size=(5, 2)) - 0.5,
                     np.ones(5), SPACE, None, 0.3, 0.05)
    q = rng.uniform(size=(3, 2))
    mean, var = pol.mean_and_variance(q)
    z = np.random.default_rng(7).standard_normal((3, 2))
    np.testing.assert_allclose(pol.sample(q, np.random.default_rng(7)),
                               SPACE.lower + SPACE.width * (mean + np.sqrt(var)[:, None] * z),
                               rtol=0, atol=1e-14)


def test_crkr_non_positive_definite_system_is_a_solver_error() -> None:
    # negative costs can make K + lambda C indefinite
    s = np.array([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(SolverError, match=r"^CRKR: K \+ lambda C is not positive definite$"):
        CRKRPolicy(s, np.zeros((2, 2)), np.array([-1e3, 1.0]), SPACE, None, 0.1, 1.0)


def test_crkr_defaults_seed_history_and_cost_scale_reach_the_fit() -> None:
    search = CRKR(SPACE, 2)
    assert (search.bandwidth, search.ridge, search.cost_scale, search.popsize) == (
        0.1, 0.01, 1.0, 10)
    a, b = (CRKR(SPACE, 2, context_space=CONTEXTS, n_history=5, cost_scale=4.0, seed=3)
            for _ in range(2))
    _, _, c = _tell(a, np.random.default_rng(0), 8)
    _tell(b, np.random.default_rng(0), 8)
    s = np.zeros((2, 2))
    np.testing.assert_array_equal(a.ask(s), b.ask(s))  # the same seed, the same draws
    assert not np.array_equal(CRKR(SPACE, 2, seed=3).ask(s), CRKR(SPACE, 2, seed=4).ask(s))
    pol = a.policy
    assert isinstance(pol, CRKRPolicy)
    assert a.history.costs.shape == (5,) and pol.contexts.shape == (5, 2)
    np.testing.assert_array_equal(pol.costs, c[-5:] / 4.0)
    # the contexts are scaled by the context box: [-1, 1] -> [0, 1]
    np.testing.assert_allclose(pol.contexts, (a.history.contexts + 1.0) / 2.0, atol=1e-15)
    np.testing.assert_allclose(pol.targets, SPACE.to_unit(a.history.params) - 0.5, atol=1e-15)


def test_a_restored_crkr_refits_its_policy() -> None:
    a = CRKR(SPACE, 2, bandwidth=0.3, seed=1)
    _tell(a, np.random.default_rng(2), 6)
    b = CRKR(SPACE, 2, bandwidth=0.3, seed=8)
    b.load_state_dict(a.state_dict())
    s = np.array([[0.1, -0.2], [0.5, 0.5]])
    np.testing.assert_array_equal(b.mean(s), a.mean(s))
    assert not np.allclose(b.mean(s), SPACE.center)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"bandwidth": 0.0}, r"^bandwidth must be a finite value > 0, got 0\.0$"),
    ({"ridge": -1.0}, r"^ridge must be a finite value > 0, got -1\.0$"),
    ({"cost_scale": np.inf}, r"^cost_scale must be a finite value > 0, got inf$"),
    ({"n_history": 0}, r"^n_history must be a positive integer or None, got 0$"),
    ({"popsize": 0}, r"^popsize must be a positive integer, got 0$"),
    ({"context_space": BoxSpace.uniform(3, 0.0, 1.0)},
     r"^context_space must be a BoxSpace of dimension 2$"),
])
def test_crkr_bad_options(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        CRKR(SPACE, 2, **kwargs)


def test_crkr_policy_checks_the_context_dimension() -> None:
    pol = CRKRPolicy(np.zeros((1, 2)), np.zeros((1, 2)), np.ones(1), SPACE, None, 0.1, 0.1)
    with pytest.raises(ShapeError, match=r"^contexts must have shape \(any, 2\), got shape "
                                         r"\(1, 3\)$"):
        pol.mean_and_variance(np.zeros((1, 3)))


# -- VIP -------------------------------------------------------------------------------------
def _vip_policy(n: int, min_samples: int) -> VIPPolicy:
    rng = np.random.default_rng(11)
    z = rng.uniform(size=(n, 4))
    return VIPPolicy(z, rng.uniform(size=n), SPACE, None, VIPSettings(n_iterations=1,
                                                                      n_act=2.0), min_samples)


def test_vip_policy_before_and_at_min_samples() -> None:
    s = np.array([[0.3, 0.6], [0.5, 0.5], [0.1, 0.9]])
    before = _vip_policy(7, 8)
    np.testing.assert_array_equal(before.mean(s), np.tile(SPACE.center, (3, 1)))
    np.testing.assert_array_equal(before.sample(s, np.random.default_rng(4)),
                                  SPACE.sample_uniform(np.random.default_rng(4), 3))
    at = _vip_policy(8, 8)  # min_samples reached: the estimate of Algorithm 3
    cond = at.conditional(s)
    np.testing.assert_allclose(at.mean(s), SPACE.lower + SPACE.width * cond.mean, atol=1e-14)
    assert not np.allclose(at.mean(s), SPACE.center)
    # w = mu + V sqrt(L) z with Sigma = V L V^T: the draws of the generator (round-off 1e-12)
    z = np.random.default_rng(4).standard_normal((3, 2))
    eig, vec = np.linalg.eigh(cond.covariance)
    unit = cond.mean + np.einsum("bij,bj->bi", vec * np.sqrt(eig)[:, None, :], z)
    np.testing.assert_allclose(at.sample(s, np.random.default_rng(4)),
                               SPACE.lower + SPACE.width * unit, rtol=0, atol=1e-12)


def test_vip_defaults_seed_history_and_settings_reach_the_search() -> None:
    search = VIP(SPACE, 2)
    assert search.popsize == 10 and search.min_samples == 8  # max(2 (2 + 2), ceil(5))
    assert search.settings == VIPSettings()
    settings = VIPSettings(n_iterations=1, n_act=2.0)
    a, b = (VIP(SPACE, 2, settings=settings, n_history=9, min_samples=4, popsize=6, seed=3)
            for _ in range(2))
    assert a.settings is settings and a.popsize == 6
    rng = np.random.default_rng(0)
    for _ in range(2):
        s = rng.uniform(-1.0, 1.0, (6, 2))
        wa, wb = a.ask(s), b.ask(s)
        np.testing.assert_array_equal(wa, wb)
        c = np.sum(wa**2, axis=1)
        a.tell(s, wa, c)
        b.tell(s, wb, c)
    assert a.history.costs.shape == (9,)
    pol = a.policy
    assert isinstance(pol, VIPPolicy) and pol.context_space is None and pol.min_samples == 4
    np.testing.assert_array_equal(pol.samples[:, :2], a.history.contexts)
    np.testing.assert_allclose(pol.samples[:, 2:], SPACE.to_unit(a.history.params), atol=1e-15)
    scaled = VIP(SPACE, 2, context_space=CONTEXTS, settings=settings, min_samples=4)
    s = rng.uniform(-1.0, 1.0, (6, 2))
    w = scaled.ask(s)
    scaled.tell(s, w, np.sum(w**2, axis=1))
    pol = scaled.policy
    assert isinstance(pol, VIPPolicy) and pol.context_space is CONTEXTS
    np.testing.assert_allclose(pol.samples[:, :2], (s + 1.0) / 2.0, atol=1e-15)
    assert not np.array_equal(VIP(SPACE, 2, seed=3).ask(s), VIP(SPACE, 2, seed=4).ask(s))


def test_vip_min_samples_and_history_at_their_bounds() -> None:
    assert VIP(SPACE, 2, min_samples=5).min_samples == 5  # = ceil(n_act)
    assert VIP(SPACE, 2, min_samples=2, settings=VIPSettings(n_act=2.0)).min_samples == 2
    assert VIP(SPACE, 2, n_history=8).min_samples == 8


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n_history": 0}, r"^n_history must be a positive integer or None, got 0$"),
    ({"n_history": 7}, r"^n_history = 7 must be at least min_samples = 8$"),
    ({"min_samples": 4.5}, r"^min_samples must be an integer >= max\(2, n_act\), got 4\.5$"),
    ({"min_samples": 8.5}, r"^min_samples must be an integer >= max\(2, n_act\), got 8\.5$"),
    ({"min_samples": 4}, r"^min_samples must be an integer >= max\(2, n_act\), got 4$"),
    ({"min_samples": 1, "settings": VIPSettings(n_act=1.0)},
     r"^min_samples must be an integer >= max\(2, n_act\), got 1$"),
    ({"min_samples": True}, r"^min_samples must be an integer >= max\(2, n_act\), got True$"),
])
def test_vip_bad_options(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        VIP(SPACE, 2, **kwargs)


# -- RWR -------------------------------------------------------------------------------------
def test_rwr_fits_a_history_of_two_samples() -> None:
    # n_history = 2 of a batch of 3: the line through the two newest samples (no ridge;
    # round-off, 1e-12)
    space = BoxSpace.uniform(1, -5.0, 5.0)
    rwr = RWR(space, 1, popsize=3, n_history=2, ridge=0.0, seed=0)
    s = np.array([[0.0], [1.0], [-1.0]])
    w = rwr.ask(s)
    rwr.tell(s, w, [1.0, 2.0, 3.0])
    gain = rwr.policy.mean(s[1:])
    np.testing.assert_allclose(gain, w[1:], atol=1e-12)


def test_rwr_update_is_the_weighted_fit_with_ridge_beta_and_floor() -> None:
    # one update against weighted_linear_regression(phi, w, rwr_weights(C, beta), ridge) plus
    # diag((sigma_min width)^2), on a box of widths 4 and 10 (round-off, 1e-12)
    space = BoxSpace([-2.0, 0.0], [2.0, 10.0])
    rwr = RWR(space, 2, popsize=6, beta=3.0, ridge=0.5, min_exploration=0.02, seed=1)
    rng = np.random.default_rng(3)
    s = rng.normal(size=(6, 2))
    w = rwr.ask(s)
    c = rng.uniform(size=6)
    rwr.tell(s, w, c)
    gain, cov = weighted_linear_regression(context_features(s, 2), w, rwr_weights(c, 3.0), 0.5)
    pol = rwr.policy
    assert isinstance(pol, LinearGaussianPolicy)
    np.testing.assert_allclose(pol.gain, gain, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pol.covariance, cov + np.diag([0.08**2, 0.2**2]), rtol=0,
                               atol=1e-12)
    assert not np.allclose(gain, weighted_linear_regression(context_features(s, 2), w,
                                                            rwr_weights(c, 3.0))[0])


def test_rwr_messages() -> None:
    # n_history = 1 was accepted before, and every tell then failed (a regression on one
    # sample); it is refused up front, as are 0 and True
    for bad in (1, 0, True):
        with pytest.raises(ConfigError, match=rf"^n_history must be an integer >= 2 \(the "
                                              rf"regression of step 2 needs 2 samples\) or "
                                              rf"None, got {bad!r}$"):
            RWR(BoxSpace.uniform(1, -5.0, 5.0), 1, popsize=3, n_history=bad, seed=0)
    RWR(BoxSpace.uniform(1, -5.0, 5.0), 1, popsize=3, n_history=2, seed=0)
    with pytest.raises(ShapeError, match=r"^costs must have shape \(any,\), got shape "
                                         r"\(1, 2\)$"):
        rwr_weights(np.ones((1, 2)), 1.0)


def test_weighted_regression_ridge_zero_weights_and_messages() -> None:
    # A^T = (Phi^T D Phi + lambda I)^-1 Phi^T D W with normalized d (seed 5, round-off 1e-12)
    rng = np.random.default_rng(5)
    phi = np.hstack([np.ones((7, 1)), rng.normal(size=(7, 2))])
    w = rng.normal(size=(7, 2))
    d = rng.uniform(0.2, 1.0, 7)
    d[2] = 0.0  # a zero weight drops the row
    dn = d / d.sum()
    ref = np.linalg.solve(phi.T @ (dn[:, None] * phi) + 0.3 * np.eye(3), phi.T @ (dn[:, None] * w))
    gain, _ = weighted_linear_regression(phi, w, d, ridge=0.3)
    np.testing.assert_allclose(gain, ref.T, rtol=0, atol=1e-12)
    keep = d > 0
    np.testing.assert_allclose(weighted_linear_regression(phi, w, d)[0],
                               weighted_linear_regression(phi[keep], w[keep], d[keep])[0],
                               rtol=0, atol=1e-12)
    with pytest.raises(ConfigError, match=r"^weights must be non-negative and not all zero$"):
        weighted_linear_regression(phi, w, -d)
    negative = d.copy()
    negative[0] = -0.01  # one negative weight, a positive sum
    with pytest.raises(ConfigError, match=r"^weights must be non-negative and not all zero$"):
        weighted_linear_regression(phi, w, negative)
    with pytest.raises(ShapeError, match=r"^features must have shape \(any, any\), got shape "
                                         r"\(7,\)$"):
        weighted_linear_regression(phi[:, 0], w, d)
    with pytest.raises(ShapeError, match=r"^targets must have shape \(7, any\), got shape "
                                         r"\(6, 2\)$"):
        weighted_linear_regression(phi, w[:6], d)
    with pytest.raises(ShapeError, match=r"^weights must have shape \(7,\), got shape \(6,\)$"):
        weighted_linear_regression(phi, w, d[:6])


def test_rwr_defaults() -> None:
    rwr = RWR(SPACE, 2)
    assert (rwr.popsize, rwr.beta, rwr.min_exploration, rwr.ridge) == (20, 10.0, 0.0, 1e-9)
    pol = rwr.policy
    assert isinstance(pol, LinearGaussianPolicy)
    np.testing.assert_array_equal(pol.mean(np.ones((1, 2))), [SPACE.center])
    np.testing.assert_allclose(pol.covariance, np.diag([0.4**2, 0.4**2]), rtol=1e-15)


def test_vip_model_target_weights_by_hand() -> None:
    # target_weights="model" (the original variational algorithm): iteration 2 weights the
    # samples by the density of iteration 1's Gaussian (normalized to a maximum of 1 per
    # situation). With the M-projection every step is a public function: the weighted ML
    # Gaussian of p_R (alpha = 0). Two situations, seed 12; the two sides do the same
    # arithmetic except the Gaussian density (scipy), round-off 1e-9.
    rng = np.random.default_rng(12)
    n, ds, d = 40, 1, 3
    z = rng.uniform(size=(n, d))
    costs = np.sum((z[:, 1:] - 0.3 * z[:, :1]) ** 2, axis=1)
    s_t = np.array([[0.4], [0.8]])
    settings = VIPSettings(projection="m", n_iterations=2, target_weights="model", n_act=3.0,
                           initial_std=0.5)
    est = vip_estimate(z, costs, s_t, settings)
    for b in range(2):
        mu0 = np.array([[s_t[b, 0], 0.5, 0.5]])
        precision = np.array([1e6, 1e-4, 1e-4])
        log_w = -0.5 * np.sum(((z - mu0) / 0.5) ** 2, axis=1)[None]
        priors = [0.25 * np.eye(d)[None]]
        for _ in range(2):
            ell = target_log_probabilities(z[:, :ds], costs, log_w - log_w.max(), n_act=3.0,
                                           penalty=10.0)
            problem = ProjectionProblem(z, ell, mu0, precision, np.stack(priors, axis=1), 1e-9)
            params = ProjectionParams(ell - ell.max(), np.array([-np.inf]), np.zeros(1),
                                      np.full((1, d), np.log(0.25)),
                                      np.full((1, len(priors)), np.log(0.1)))
            model = model_gaussian(problem, params)
            priors.append(model.covariance)
            log_w = multivariate_normal(model.mean[0], model.covariance[0]).logpdf(z)[None]
        np.testing.assert_allclose(est.mean[b], model.mean[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(est.covariance[b], model.covariance[0], rtol=0, atol=1e-9)
    other = vip_estimate(z, costs, s_t, VIPSettings(projection="m", n_iterations=2, n_act=3.0,
                                                    initial_std=0.5))
    assert not np.allclose(other.covariance, est.covariance, atol=1e-6)
