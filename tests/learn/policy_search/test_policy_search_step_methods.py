"""REINFORCE, GPOMDP, eNAC and PoWER (Sec. 9.2): estimators against the analytic gradient of a
quadratic expected cost, eNAC against F^-1 g, PoWER as a weighted average, learning on a
per-step quadratic toy, bad input."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    ENAC,
    GPOMDP,
    REINFORCE,
    BoxSpace,
    GaussianStepSearch,
    PoWER,
    RolloutEvaluator,
    StepOutcome,
    StepRollout,
    enac_gradient,
    gpomdp_gradient,
    optimize,
    power_delta,
    reinforce_gradient,
)
from ocskills.learn.policy_search.enac import summed_scores

T = 5
SPACE = BoxSpace.uniform(3, 0.0, 1.0)  # unit-cube coordinates = parameter units
W_STAR = np.array([0.5, 0.4, 0.7])
A = np.diag([1.0, 4.0, 2.0])
W0 = np.array([0.3, 0.5, 0.6])
SIGMA = np.array([0.1, 0.05, 0.08])


def step_costs(step_params: FloatArray) -> FloatArray:
    """q_t = 1/(2T) (w_t - w*)^T A (w_t - w*): E[C] = J(w) + const, dJ/dw = A (w - w*)."""
    d = step_params - W_STAR
    return 0.5 * np.einsum("...i,ij,...j->...", d, A, d) / T


def toy_rollout(step_params: FloatArray, rng: np.random.Generator) -> StepOutcome:
    return StepOutcome(step_costs(step_params), 0.0, None)


def batches(rng: np.random.Generator, n_batches: int,
            k: int) -> list[tuple[FloatArray, FloatArray]]:
    """Per-step noise (k, T, 3) around W0 and the step costs (k, T), n_batches times."""
    out = []
    for _ in range(n_batches):
        e = rng.standard_normal((k, T, 3)) * SIGMA
        out.append((e, step_costs(W0 + e)))
    return out


Estimator = Callable[[FloatArray, FloatArray], FloatArray]


@pytest.mark.parametrize(("estimator", "expected"), [
    (lambda e, q: reinforce_gradient(e, q, SIGMA), A @ (W0 - W_STAR)),
    (lambda e, q: gpomdp_gradient(e, q, SIGMA), A @ (W0 - W_STAR)),
    # eNAC: F = T diag(sigma^-2), so F^-1 grad J = sigma^2 / T * A (w - w*)
    (lambda e, q: enac_gradient(e, q, SIGMA)[0], SIGMA**2 / T * (A @ (W0 - W_STAR))),
], ids=["reinforce", "gpomdp", "enac"])
def test_gradient_estimators_are_unbiased_on_the_quadratic(estimator: Estimator,
                                                          expected: FloatArray) -> None:
    """Mean of 200 batches of 500 roll-outs (seed 0) within 5 standard errors of the analytic
    value (the batch baselines add an O(1/K) bias, far below that)."""
    est = np.array([estimator(e, q) for e, q in batches(np.random.default_rng(0), 200, 500)])
    se = est.std(axis=0, ddof=1) / np.sqrt(est.shape[0])
    np.testing.assert_array_less(np.abs(est.mean(axis=0) - expected), 5 * se)


def test_gpomdp_has_lower_variance_than_reinforce() -> None:
    """Later noise does not multiply earlier costs: smaller spread over batches (seed 1)."""
    data = batches(np.random.default_rng(1), 100, 200)
    rf = np.array([reinforce_gradient(e, q, SIGMA) for e, q in data])
    gp = np.array([gpomdp_gradient(e, q, SIGMA) for e, q in data])
    assert np.all(gp.std(axis=0) < rf.std(axis=0))


def test_enac_is_the_inverse_sample_fisher_times_the_sample_gradient() -> None:
    """[g; J] by least squares equals cov(psi)^-1 cov(psi, C) to round-off (rtol 1e-9)."""
    e, q = batches(np.random.default_rng(2), 1, 50)[0]
    psi = e.sum(axis=1) / SIGMA**2
    c = q.sum(axis=1)
    fisher = np.cov(psi.T, bias=True)
    g = ((psi - psi.mean(axis=0)) * (c - c.mean())[:, None]).mean(axis=0)
    g_nac, baseline = enac_gradient(e, q, SIGMA)
    np.testing.assert_allclose(g_nac, np.linalg.solve(fisher, g), rtol=1e-9)
    np.testing.assert_allclose(baseline, c.mean() - psi.mean(axis=0) @ g_nac, rtol=1e-9)


def test_enac_fisher_matches_the_analytic_fisher_of_the_gaussian_policy() -> None:
    """cov of eNAC's regressors (its F_hat) -> F = T diag(sigma^-2) of the per-step Gaussian
    policy (log-likelihood sum_t -|e_t / sigma|^2 / 2): 20 000 roll-outs (seed 4), every entry
    within 5 standard errors (diagonal sqrt(2 / K) F_ii, off-diagonal sqrt(F_ii F_jj / K))."""
    k = 20_000
    e = np.random.default_rng(4).standard_normal((k, T, 3)) * SIGMA
    fisher_hat = np.cov(summed_scores(e, SIGMA).T)
    fisher = T * np.diag(SIGMA**-2.0)
    d = np.sqrt(np.diag(fisher))
    se = np.outer(d, d) / np.sqrt(k)
    se[np.diag_indices(3)] *= np.sqrt(2.0)
    np.testing.assert_array_less(np.abs(fisher_hat - fisher), 5 * se)


def test_power_with_episode_noise_is_the_reward_weighted_average() -> None:
    """T = 1: delta = sum_k Q_k eps_k / sum_k Q_k, Q = exp(-h normalized cost); round-off."""
    rng = np.random.default_rng(3)
    e = rng.standard_normal((8, 1, 3)) * SIGMA
    c = step_costs(W0 + e)
    q_w = np.exp(-10.0 * (c[:, 0] - c.min()) / (c.max() - c.min()))
    expected = (q_w[:, None] * e[:, 0]).sum(axis=0) / q_w.sum()
    np.testing.assert_allclose(power_delta(e, c, SIGMA, h=10.0), expected, rtol=1e-12)
    # a basis equal for all parameters gives W_t proportional to I: the same update
    np.testing.assert_allclose(power_delta(e, c, SIGMA, np.full(e.shape, 0.3), h=10.0),
                               expected, rtol=1e-12)


MAKERS: dict[str, Callable[[int], GaussianStepSearch]] = {
    "reinforce": lambda s: REINFORCE(SPACE, T, W0, learning_rate=0.1, exploration_rate=0.05,
                                     popsize=20, seed=s),
    "gpomdp": lambda s: GPOMDP(SPACE, T, W0, learning_rate=0.1, exploration_rate=0.05,
                               popsize=20, seed=s),
    "enac": lambda s: ENAC(SPACE, T, W0, learning_rate=100.0, exploration_rate=0.05,
                           popsize=20, seed=s),
    "power": lambda s: PoWER(SPACE, T, W0, exploration_rate=0.05, popsize=20, seed=s),
}


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_each_method_lowers_the_cost_of_the_quadratic_toy(name: str) -> None:
    """J(w0) - J(w*) = 0.0375; after 2000 roll-outs (seed 0) below 5 % of it."""
    result = optimize(MAKERS[name](0), RolloutEvaluator(toy_rollout, seed=1), n_episodes=2000)
    d0, d1 = W0 - W_STAR, result.mean - W_STAR
    assert 0.5 * d1 @ A @ d1 < 0.05 * (0.5 * d0 @ A @ d0)


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_a_restored_step_search_continues_identically(name: str) -> None:
    a, b = MAKERS[name](4), MAKERS[name](7)
    ev = RolloutEvaluator(toy_rollout, seed=1)
    params, noise = a.ask_steps()
    a.tell_rollouts(params, ev.rollouts(params, noise))
    b.load_state_dict(a.state_dict())
    np.testing.assert_array_equal(a.ask_steps()[1], b.ask_steps()[1])


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("build", "message"), [
    (lambda: REINFORCE(SPACE, T, learning_rate=0.0),
     r"learning_rate must be finite and > 0, got 0\.0"),
    (lambda: GPOMDP(SPACE, T, popsize=1), r"popsize must be an integer >= 2, got 1"),
    (lambda: ENAC(SPACE, T, exploration_rate=-0.1),
     r"exploration_rate must be finite and > 0, got -0\.1"),
    (lambda: PoWER(SPACE, T, h=0.0), r"h must be finite and > 0, got 0\.0"),
    (lambda: PoWER(SPACE, T, noise="trajectory"),
     r"noise must be 'step' or 'episode', got 'trajectory'"),
    (lambda: REINFORCE(SPACE, 0), r"n_steps must be a positive integer, got 0"),
])
def test_bad_configuration_is_a_config_error(build: Callable[[], object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build()


def test_enac_needs_more_rollouts_than_parameters() -> None:
    search = ENAC(SPACE, T, popsize=3, seed=0)
    params, noise = search.ask_steps()
    with pytest.raises(ShapeError, match=r"e \(eNAC needs at least dim \+ 1 roll-outs\) must have "
                                         r"shape \(4, any, 3\), got shape \(3, 5, 3\)"):
        search.tell_rollouts(params, RolloutEvaluator(toy_rollout, seed=1).rollouts(params, noise))


def test_mixed_basis_records_are_rejected() -> None:
    search = PoWER(SPACE, T, popsize=2, seed=0)
    params, noise = search.ask_steps()
    recs = [StepRollout(np.ones(T), noise[0], 0.0, np.ones((T, 3))),
            StepRollout(np.ones(T), noise[1], 0.0, None)]
    with pytest.raises(ConfigError,
                       match="either every roll-out carries basis activations or none does"):
        search.tell_rollouts(params, recs)
