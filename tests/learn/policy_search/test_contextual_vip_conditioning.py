"""VIP (ch. 10) against independent formulas: the Gaussian conditioning of Sec. 10.4.4, the
settings' checks, Algorithm 3's wiring in ``vip_estimate`` and the reward transformation of
Sec. 10.4.3 (written for the survivors of the session-10 mutation run)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.policy_search import BoxSpace, VIPSettings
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
    target_log_probabilities,
    vip_estimate,
)

SPACE = BoxSpace.uniform(2, -2.0, 2.0)


def _joint(seed: int, b: int, d: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(b, d, d))
    return rng.normal(size=(b, d)), a @ np.swapaxes(a, 1, 2) + 0.5 * np.eye(d)


@pytest.mark.parametrize("ds", [1, 2, 3])
def test_condition_gaussian_is_the_precision_form(ds: int) -> None:
    # pi(w | s) of N([s; w] | mu, Sigma) with Lambda = Sigma^-1: covariance Lambda_ww^-1, mean
    # mu_w - Lambda_ww^-1 Lambda_ws (s - mu_s) (Bishop, eq. 2.73, 2.75): an independent route
    # to Sec. 10.4.4's mu_w + Sigma_ws Sigma_ss^-1 (s - mu_s),
    # Sigma_ww - Sigma_ws Sigma_ss^-1 Sigma_sw.
    # Three situations of D = 5, seed 3; round-off 1e-10.
    mean, cov = _joint(3, 3, 5)
    s = np.random.default_rng(4).normal(size=(3, ds))
    out = condition_gaussian(mean, cov, s)
    assert out.mean.shape == (3, 5 - ds) and out.covariance.shape == (3, 5 - ds, 5 - ds)
    for b in range(3):
        lam = np.linalg.inv(cov[b])
        c = np.linalg.inv(lam[ds:, ds:])
        mu = mean[b, ds:] - c @ lam[ds:, :ds] @ (s[b] - mean[b, :ds])
        np.testing.assert_allclose(out.mean[b], mu, rtol=0, atol=1e-10)
        np.testing.assert_allclose(out.covariance[b], c, rtol=0, atol=1e-10)
        np.testing.assert_array_equal(out.covariance[b], out.covariance[b].T)


def test_condition_gaussian_symmetrizes_the_covariance() -> None:
    # an asymmetric input block Sigma_ww (as round-off leaves it): the result is the symmetric
    # part of Sigma_ww minus the (symmetric) Schur term; without cross-covariance exactly that
    mean = np.zeros((1, 3))
    cov = np.array([[[2.0, 0.0, 0.0], [0.0, 1.0, 0.3], [0.0, 0.1, 1.0]]])
    out = condition_gaussian(mean, cov, np.array([[1.0]]))
    np.testing.assert_array_equal(out.covariance[0], [[1.0, 0.2], [0.2, 1.0]])
    np.testing.assert_array_equal(out.mean[0], [0.0, 0.0])


# -- VIPSettings' checks (messages in full) --------------------------------------------------
_POSITIVE = ("n_act", "penalty", "initial_std", "rho_scale", "prior_state_variance",
             "prior_param_variance", "initial_alpha", "initial_k", "initial_c")


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"projection": "x"}, r"^projection must be 'i' or 'm', got 'x'$"),
    ({"target_weights": "w"}, r"^target_weights must be 'v' or 'model', got 'w'$"),
    ({"penalty_reference": "mean"},
     r"^penalty_reference must be 'none', 'max' or 'sum', got 'mean'$"),
    ({"n_iterations": 0}, r"^n_iterations must be a positive integer, got 0$"),
    ({"n_iterations": 2.5}, r"^n_iterations must be a positive integer, got 2\.5$"),
    ({"n_iterations": True}, r"^n_iterations must be a positive integer, got True$"),
    ({"n_gradient_steps": 0}, r"^n_gradient_steps must be a positive integer, got 0$"),
    ({"n_gradient_steps": 1.5}, r"^n_gradient_steps must be a positive integer, got 1\.5$"),
    ({"initial_state_std": 0.0}, r"^initial_state_std must be > 0, got 0\.0$"),
    ({"initial_state_std": -1.0}, r"^initial_state_std must be > 0, got -1\.0$"),
    ({"initial_state_std": np.inf}, r"^initial_state_std must be > 0, got inf$"),
    ({"initial_state_std": np.nan}, r"^initial_state_std must be > 0, got nan$"),
    *[({key: bad}, rf"^{key} must be a finite value > 0, got {text}$")
      for key in _POSITIVE for bad, text in ((0.0, r"0\.0"), (np.inf, "inf"), (np.nan, "nan"))],
    ({"n_act": 0.5}, r"^n_act must be >= 1, got 0\.5$"),
    ({"ridge": -1e-9}, r"^ridge must be >= 0, got -1e-09$"),
    ({"ridge": np.inf}, r"^ridge must be >= 0, got inf$"),
    ({"ridge": np.nan}, r"^ridge must be >= 0, got nan$"),
])
def test_vip_settings_refuse(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        VIPSettings(**kwargs)


def test_vip_settings_accept_their_bounds() -> None:
    s = VIPSettings(n_iterations=1, n_gradient_steps=1, n_act=1.0, ridge=0.0,
                    initial_state_std=1e-3, projection="m", target_weights="model",
                    penalty_reference="sum")
    assert (s.n_iterations, s.n_gradient_steps, s.n_act, s.ridge) == (1, 1, 1.0, 0.0)
    assert VIPSettings(n_iterations=3.0).n_iterations == 3  # type: ignore[arg-type]
    assert VIPSettings(penalty_reference="max").penalty_reference == "max"
    tiny: dict = {k: 1e-300 for k in _POSITIVE if k != "n_act"}
    assert VIPSettings(**tiny).initial_c == 1e-300


# -- vip_estimate: Algorithm 3 step by step, one situation at a time ---------------------------
def _algorithm3(z: np.ndarray, costs: np.ndarray, s: np.ndarray, st: VIPSettings
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 3 for one situation ``s`` from the public steps (Sec. 10.4.2-10.4.3).

    ``C_0 = {Sigma_0}`` (if included) with ``Sigma_0 = diag(std0^2)``, ``mu_0 = [s; 0.5]``,
    ``v`` from ``N(z | mu_0, Sigma_0)`` (scipy), then per iteration: ``p_R`` from the weights,
    a new ``c_j`` per new covariance, the I-projection from ``p_R`` or the last ``v`` (or the
    M-projection, ``alpha = 0``), its Gaussian appended to ``C``.
    """
    d, ds = z.shape[1], s.size
    mu0 = np.concatenate([s, np.full(d - ds, 0.5)])[None]
    std0 = np.full(d, st.initial_std)
    if st.initial_state_std is not None:
        std0[:ds] = st.initial_state_std
    covs = [np.diag(std0**2)[None]] if st.include_initial_covariance else []
    precision = np.concatenate([np.full(ds, 1.0 / st.prior_state_variance),
                                np.full(d - ds, 1.0 / st.prior_param_variance)])
    log_v = multivariate_normal(mu0[0], np.diag(std0**2)).logpdf(z)[None]
    params = ProjectionParams(log_v - log_v.max(), np.log([st.initial_alpha]),
                              np.log([st.initial_k]), np.log(std0**2)[None], np.zeros((1, 0)))
    log_w, values = params.log_v, []
    for _ in range(st.n_iterations):
        ell = target_log_probabilities(z[:, :ds], costs, log_w, n_act=st.n_act,
                                       penalty=st.penalty, reference=st.penalty_reference,
                                       use_baseline=st.use_baseline, rho_scale=st.rho_scale)
        new_c = np.full((1, len(covs) - params.log_c.shape[1]), np.log(st.initial_c))
        params = params._replace(log_c=np.hstack([params.log_c, new_c]))
        prior = np.stack(covs, axis=1) if covs else np.zeros((1, 0, d, d))
        problem = ProjectionProblem(z, ell, mu0, precision, prior, st.ridge)
        if st.projection == "i":
            if st.start_from_target:
                params = params._replace(log_v=ell - ell.max())
            params, value = minimize_iprojection(problem, params, st.n_gradient_steps,
                                                 learn_sigma2=st.learn_sigma2)
            fitted = params
        else:
            params = params._replace(log_v=ell - ell.max())
            fitted = params._replace(log_alpha=np.array([-np.inf]))
            value = iprojection_objective(problem, fitted, gradient=False)[0]
        model = model_gaussian(problem, fitted)
        covs.append(model.covariance)
        values.append(value[0])
        if st.target_weights == "v":
            log_w = params.log_v
        else:
            log_w = multivariate_normal(model.mean[0], model.covariance[0]).logpdf(z)[None]
            log_w = log_w - log_w.max()
    return model.mean[0], model.covariance[0], params.log_v[0], np.array(values)


_ALGORITHM3_CASES = {
    "i-options": VIPSettings(n_iterations=2, n_gradient_steps=3, n_act=3.0, penalty=4.0,
                             penalty_reference="max", initial_std=0.7, initial_state_std=0.3,
                             start_from_target=False, learn_sigma2=False, initial_alpha=2.0,
                             initial_k=0.5, initial_c=0.2, rho_scale=1.5,
                             prior_state_variance=1e-4, prior_param_variance=1e2, ridge=1e-6),
    "i-no-sigma0": VIPSettings(n_iterations=3, n_gradient_steps=2, n_act=2.5, penalty=6.0,
                               penalty_reference="sum", include_initial_covariance=False,
                               use_baseline=False, initial_std=0.6, target_weights="model"),
    "i-defaults": VIPSettings(n_iterations=2, n_gradient_steps=4),
    "m-options": VIPSettings(projection="m", n_iterations=3, n_act=4.0, penalty=3.0,
                             initial_std=0.4, initial_state_std=0.8, rho_scale=0.5,
                             prior_state_variance=1e-3, include_initial_covariance=False),
}


@pytest.mark.parametrize("case", sorted(_ALGORITHM3_CASES))
def test_vip_estimate_is_algorithm_3_per_situation(case: str) -> None:
    # three situations of one context variable and two parameters, 30 samples (seed 21). The
    # two sides do the same arithmetic but for the initial weights (scipy's log density) and
    # the batch: round-off 1e-9.
    st = _ALGORITHM3_CASES[case]
    rng = np.random.default_rng(21)
    z = rng.uniform(size=(30, 3))
    costs = 3.0 * np.sum((z[:, 1:] - 0.6 * z[:, :1] - 0.1) ** 2, axis=1)
    s_t = np.array([[0.15], [0.5], [0.9]])
    est = vip_estimate(z, costs, s_t, st)
    assert est.objective.shape == (3, st.n_iterations)
    for b in range(3):
        mean, cov, log_v, values = _algorithm3(z, costs, s_t[b], st)
        np.testing.assert_allclose(est.mean[b], mean, rtol=0, atol=1e-9)
        np.testing.assert_allclose(est.covariance[b], cov, rtol=0, atol=1e-9)
        np.testing.assert_allclose(est.log_v[b], log_v, rtol=0, atol=1e-9)
        np.testing.assert_allclose(est.objective[b], values, rtol=1e-9, atol=1e-9)


# -- VIPPolicy: the context check, repeated situations, chunks of 64 --------------------------
def _policy(n: int = 12, ds: int = 2) -> VIPPolicy:
    rng = np.random.default_rng(31)
    z = rng.uniform(size=(n, ds + 2))
    return VIPPolicy(z, np.sum((z[:, ds:] - 0.4) ** 2, axis=1), SPACE, None,
                     VIPSettings(n_iterations=1, n_gradient_steps=1, n_act=2.0), 4)


def test_vip_policy_checks_the_context_dimension() -> None:
    policy = _policy()
    message = r"^contexts must have shape \(any, 2\), got shape \(1, 3\)$"
    for call in (policy.conditional, policy.mean):
        with pytest.raises(ShapeError, match=message):
            call(np.zeros((1, 3)))
    with pytest.raises(ShapeError, match=message):
        policy.sample(np.zeros((1, 3)), np.random.default_rng(0))


def test_vip_policy_on_one_repeated_situation() -> None:
    # three equal rows of two equal values: one estimate, repeated row by row (exact)
    policy = _policy()
    s = np.full((3, 2), 0.2)
    cond = policy.conditional(s)
    alone = policy.conditional(s[:1])
    assert cond.mean.shape == (3, 2) and cond.covariance.shape == (3, 2, 2)
    np.testing.assert_array_equal(cond.mean, np.repeat(alone.mean, 3, axis=0))
    np.testing.assert_array_equal(cond.covariance, np.repeat(alone.covariance, 3, axis=0))


def test_vip_policy_estimates_more_than_one_chunk() -> None:
    # 65 distinct situations are estimated in chunks of 64 and 1; each row as if alone
    # (independent per situation: round-off 1e-12)
    policy = _policy(ds=1)
    s = np.linspace(0.0, 1.0, 65)[:, None]
    cond = policy.conditional(s)
    assert cond.mean.shape == (65, 2)
    for row in (0, 63, 64):
        alone = policy.conditional(s[row:row + 1])
        np.testing.assert_allclose(cond.mean[row], alone.mean[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(cond.covariance[row], alone.covariance[0], rtol=0, atol=1e-12)


# -- the reward transformation (Sec. 10.4.3, Algorithm 3 steps 1-4) by hand --------------------
def test_floor_relative_to_the_max_and_the_sum_per_situation() -> None:
    # two situations of three samples: r = max_j log p_j or log sum_j p_j per row (exact up to
    # the round-off of log-sum-exp, 1e-14), then max(log p - r, -P_z)
    log_p = np.array([[-1.0, -50.0, 2.0], [0.0, np.log(3.0), -7.0]])
    np.testing.assert_array_equal(floor_log_target(log_p, 10.0, "max"),
                                  [[-3.0, -10.0, 0.0], [-np.log(3.0), 0.0, -7.0 - np.log(3.0)]])
    total = np.log(np.exp(log_p).sum(axis=1, keepdims=True))
    expected = np.maximum(log_p - total, -10.0)
    np.testing.assert_allclose(floor_log_target(log_p, 10.0, "sum"), expected, rtol=0,
                               atol=1e-14)
    assert expected[1, 2] == pytest.approx(-7.0 - np.log(4.0 + np.exp(-7.0)), abs=1e-14)
    # large log values (no overflow: the sum is taken relative to the max)
    np.testing.assert_allclose(floor_log_target(log_p + 1000.0, 10.0, "sum"), expected,
                               rtol=0, atol=1e-12)
    with pytest.raises(ConfigError, match=r"^penalty_reference must be 'none', 'max' or 'sum', "
                                          r"got 'mean'$"):
        floor_log_target(log_p, 10.0, "mean")  # type: ignore[arg-type]


def test_soften_stops_at_n_act_exactly() -> None:
    # sum_i p_i / max_j p_j = 3 = n_act already: power 1, nothing softened (exact); n_act equal
    # to the number of samples is allowed (all p equal reach it)
    log_p = np.array([[0.0, 0.0, 0.0, -np.inf], [-2.0, -2.0, -2.0, -2.0]])
    out, power = soften(log_p, 3.0)
    np.testing.assert_array_equal(power, [1.0, 1.0])
    np.testing.assert_array_equal(out, log_p)
    out, power = soften(log_p[1:], 4.0)
    np.testing.assert_array_equal(power, [1.0])
    with pytest.raises(ConfigError, match=r"^n_act = 4\.5 exceeds the 4 samples: it can never be "
                                          r"reached$"):
        soften(log_p, 4.5)


def test_cost_baseline_is_invariant_to_each_situations_weight_scale() -> None:
    # log v shifted by -800 in one situation (exp underflows unless taken relative to the
    # row's max): the same V(s) and rho as unshifted (round-off 1e-12); seed 41
    rng = np.random.default_rng(41)
    s = rng.uniform(size=(20, 2))
    costs = 1.0 + s @ np.array([1.0, -2.0]) + 0.3 * rng.normal(size=20)
    log_v = -rng.uniform(0.0, 3.0, (2, 20))
    base, rho = cost_baseline(s, costs, log_v)
    shifted_base, shifted_rho = cost_baseline(s, costs, log_v + np.array([[0.0], [-800.0]]))
    np.testing.assert_allclose(shifted_base, base, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shifted_rho, rho, rtol=1e-12)
    assert not np.allclose(base[0], base[1])
    message = (r"^VIP sample weights are all zero for a situation: no sample to fit the cost "
               r"model to$")
    log_v[1] = -np.inf
    with pytest.raises(ConfigError, match=message):
        cost_baseline(s, costs, log_v)


def test_target_without_baseline_and_with_a_reference() -> None:
    # use_baseline=False: log p_R = log v - C (the standard transformation), then soften and
    # floor; with the baseline, reference="max" puts the best sample at 0 (exact arithmetic of
    # the public steps)
    log_v = np.array([[0.0, -1.0, -0.5, -2.0]])
    costs = np.array([0.2, 0.1, 3.0, 0.4])
    s = np.array([[0.1], [0.4], [0.5], [0.9]])
    out = target_log_probabilities(s, costs, log_v, n_act=2.0, penalty=2.0, use_baseline=False)
    soft, power = soften(log_v - costs, 2.0)
    np.testing.assert_array_equal(out, np.maximum(soft, -2.0))
    assert power[0] < 1.0
    base, rho = cost_baseline(s, costs, log_v)
    log_p = log_v - (costs - base) / (2.0 * rho[:, None])
    out = target_log_probabilities(s, costs, log_v, n_act=1.5, penalty=2.0, reference="max",
                                   rho_scale=2.0)
    np.testing.assert_array_equal(out, floor_log_target(soften(log_p, 1.5)[0], 2.0, "max"))
    assert out.max() == 0.0


def test_cost_baseline_ridge_and_floor_of_a_noise_free_linear_cost() -> None:
    # C = 0.5 s exactly (one context variable, equal weights; seed 42). With the ridge r
    # relative to each variance, Sigma' = Sigma (1 + r) on the diagonal, so
    # var = c_CC ((1 + r) - 1 / (1 + r)) = c_CC (2 r + r^2) / (1 + r) (round-off of the
    # difference: 1e-5 relative); with r = 0 the residual variance is round-off and rho is its
    # floor sqrt(1e-12 c_CC) (1e-9 relative). Contexts scaled by 1e-6 change neither.
    s = np.random.default_rng(42).uniform(size=(30, 1))
    costs = 0.5 * s[:, 0]
    c_cc = np.var(costs)
    log_v = np.zeros((1, 30))
    for scale in (1.0, 1e-6):
        base, rho = cost_baseline(scale * s, costs, log_v)
        np.testing.assert_allclose(base[0], costs, rtol=0, atol=1e-9)
        np.testing.assert_allclose(rho, np.sqrt(c_cc * (2e-9 + 1e-18) / (1 + 1e-9)), rtol=1e-5)
        base, rho = cost_baseline(scale * s, costs, log_v, ridge=0.0)
        np.testing.assert_allclose(rho, np.sqrt(1e-12 * c_cc), rtol=1e-9)


def test_floor_relative_to_the_sum_of_rows_far_apart() -> None:
    # the log-sum-exp of each row relative to that row's max: a row 1000 below the other gives
    # the same result as unshifted (round-off 1e-12)
    log_p = np.array([[-1.0, -50.0, 2.0], [0.0, np.log(3.0), -7.0]])
    np.testing.assert_allclose(floor_log_target(log_p + [[0.0], [-1000.0]], 10.0, "sum"),
                               floor_log_target(log_p, 10.0, "sum"), rtol=0, atol=1e-12)
