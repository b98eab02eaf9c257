"""One template's optimized LAWER (Sec. 7.4) against references built here from its parts.

With the Gaussian state kernel (no random numbers) every quantity of a fit is rebuilt from the
thesis' formulas with dense numpy kernels and the (separately tested) LWR solver:
``Q^p(s_i, w_i)`` with the product kernel ``w^S_ij exp(-(w_i - w_j)^T D_W (w_i - w_j))``,
``V^p`` by the LWR weighted ``w^S u`` bounded by the local maximum of ch. 4.4.1 (weighted
mean where no sample is near), ``mu(s)`` clipped to ``W_p`` (``mean_init`` without support),
the variance of eq. (4.17), the clipped Gaussian draws, the warm start of the activations and
every default and message. Data: seed 5, 30 samples; tolerances 1e-12 (the same sums in
another order) unless stated.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import sparse

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError, UnknownNameError
from ocskills.learn.regression.kernel_lwr import kernel_lwr, local_max
from ocskills.learn.value import TemplateLawer, TemplateLawerSettings
from ocskills.learn.value.activations import (
    initial_activations,
    make_problem,
    optimize_activations,
)

METRIC, D_W = (3.0, 3.0), (2.0,)
BASE = TemplateLawerSettings(kernel="gauss", state_metric=METRIC, param_metric=D_W, n_opt=0,
                             m_opt=10)


def data(seed: int = 5, n: int = 30) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1.0, 1.0, (n, 2))
    w = rng.uniform(0.0, 1.0, (n, 1))
    return s, w, -((w[:, 0] - s[:, 0]) ** 2) - s[:, 1]


def gauss(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dense ``exp(-(a - b)^T D (a - b))`` with the entries below 1e-3 dropped."""
    d = np.sum(np.asarray(METRIC) * (a[:, None, :] - b[None, :, :]) ** 2, axis=2)
    k = np.exp(-d)
    return np.where(k >= 1e-3, k, 0.0)


def fitted(settings: TemplateLawerSettings = BASE) -> TemplateLawer:
    model = TemplateLawer([0.0], [1.0], settings)
    model.fit(*data())
    return model


def reference_q(s: np.ndarray, w: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Step 1: LWR on ``[s, w]`` with the product kernel."""
    k = gauss(s, s) * np.exp(-np.sum(np.asarray(D_W) * (w[:, None, :] - w[None, :, :]) ** 2, 2))
    x = np.hstack([s, w])
    return kernel_lwr(sparse.csr_matrix(k), x, y[:, None], x).value[:, 0]


def reference_v(queries: np.ndarray, s: np.ndarray, y: np.ndarray, u: np.ndarray,
                bound: bool = True) -> np.ndarray:
    """``V^p`` at queries: LWR weighted ``w^S u``, the local-max bound, the weighted mean."""
    k = sparse.csr_matrix(gauss(queries, s))
    fit = kernel_lwr(k, s, y[:, None], queries, u)
    v = np.minimum(fit.value[:, 0], local_max(k, y, 1e-3)) if bound else fit.value[:, 0]
    return np.where(fit.total > 0, v, np.sum(u * y) / np.sum(u))


def test_q_values_and_activations_of_one_fit() -> None:
    s, w, y = data()
    f = fitted().fitted
    assert f is not None
    q = reference_q(s, w, y)
    np.testing.assert_allclose(f.regressed, q, rtol=0, atol=1e-12)  # value_targets "fitted"
    np.testing.assert_allclose(f.q_values, q, rtol=0, atol=1e-12)  # advantage_q "fitted"
    assert np.max(np.abs(q - y)) > 1e-2  # the fit is no copy of the targets
    np.testing.assert_array_equal(f.targets, y)
    np.testing.assert_allclose(f.kernel.toarray(), gauss(s, s), rtol=0, atol=1e-15)
    # N_opt = 0: the activations are the uniform start eta / sum_j w_ij (eta = 1)
    np.testing.assert_array_equal(f.activations, initial_activations(f.kernel, 1.0, "uniform"))
    np.testing.assert_array_equal(f.exploration, np.ones(30))
    np.testing.assert_array_equal(f.residuals, np.zeros((30, 1)))
    assert f.exploration.shape == (30,) and f.residuals.shape == (30, 1)
    np.testing.assert_allclose(f.values, reference_v(s, s, q, f.activations), atol=1e-12)
    assert f.trees is None
    ones = fitted(replace(BASE, start="ones")).fitted
    assert ones is not None
    np.testing.assert_array_equal(ones.activations, np.ones(30))
    targets = fitted(replace(BASE, value_targets="targets")).fitted
    assert targets is not None
    np.testing.assert_array_equal(targets.regressed, y)
    np.testing.assert_allclose(targets.q_values, q, rtol=0, atol=1e-12)


def test_greedy_values_and_parameters_at_queries() -> None:
    s, w, y = data()
    # [-1.2, -1.2] lies beyond the data's corner, where the local linear fit of V^p overshoots
    # the local maximum by 0.8 and mu's LWR gives -0.58 (clipped to 0); at [0.4, -1.6] mu's
    # LWR gives 1.2 (clipped to 1); [9, 9] has no data near
    queries = np.array([[0.1, -0.2], [-1.2, -1.2], [0.4, -1.6], [9.0, 9.0]])
    for bound in (True, False):
        model = fitted(replace(BASE, bound_value=bound))
        f = model.fitted
        assert f is not None
        v, mu = model.greedy(queries)
        np.testing.assert_allclose(v, reference_v(queries, s, f.regressed, f.activations, bound),
                                   rtol=0, atol=1e-12)
        k = sparse.csr_matrix(gauss(queries, s))
        mean = kernel_lwr(k, s, w, queries, f.activations).value
        np.testing.assert_allclose(mu[:3], np.clip(mean[:3], 0.0, 1.0), rtol=0, atol=1e-12)
        assert mean[1, 0] < -0.5 and mean[2, 0] > 1.1  # both clips act
        assert mu[3, 0] == 0.5  # mean_init: the box centre
    unbounded, bounded = fitted(replace(BASE, bound_value=False)), fitted()
    assert unbounded.greedy(queries)[0][1] - bounded.greedy(queries)[0][1] > 0.5  # the bound acts
    # V^p at the data states equals the fit's values (the kept LWR terms are the fit's)
    assert bounded.fitted is not None
    np.testing.assert_allclose(bounded.greedy(s)[0], bounded.fitted.values, rtol=0, atol=1e-12)


def test_policy_variance_is_eq_4_17() -> None:
    s, w, y = data()
    settings = replace(BASE, alpha0=2.0, eta_exp=4.0)
    model = fitted(settings)
    model.fit_policy()
    f = model.fitted
    assert f is not None
    # N_opt = 0: u_exp is the uniform start for eta_exp
    np.testing.assert_array_equal(f.exploration, initial_activations(f.kernel, 4.0, "uniform"))
    assert not np.array_equal(f.exploration, f.activations)
    mu_data = model.greedy(s)[1]
    np.testing.assert_allclose(f.residuals, (w - mu_data) ** 2, rtol=0, atol=1e-12)
    queries = np.array([[0.1, -0.2], [0.5, 0.5], [9.0, 9.0]])
    k = gauss(queries, s)
    sigma2_init = (1.0 / 4.0) ** 2  # a quarter of the box width
    var = (2.0 * sigma2_init + k @ (f.exploration[:, None] * f.residuals)) / (
        2.0 + k @ f.exploration)[:, None]
    mean, std = model.distribution(queries)
    np.testing.assert_allclose(std, np.sqrt(var), rtol=1e-12, atol=0)
    assert std[2, 0] == pytest.approx(0.25, abs=1e-15)  # no data near: the prior
    np.testing.assert_array_equal(mean, model.greedy(queries)[1])
    kept = ("states", "params", "targets", "regressed", "activations", "values", "q_values",
            "kernel", "trees")
    before = fitted(settings).fitted
    assert all(getattr(f, name) is not None for name in kept[:-1])
    for name in kept[:-2]:
        np.testing.assert_array_equal(getattr(f, name), getattr(before, name))
    np.testing.assert_array_equal(f.kernel.toarray(), before.kernel.toarray())  # type: ignore[union-attr]
    # the draws: mean + std * standard normal, clipped to W_p (seed 7)
    draw = model.sample(queries, np.random.default_rng(7))
    noise = np.random.default_rng(7).standard_normal((3, 1))
    np.testing.assert_array_equal(draw, np.clip(mean + std * noise, 0.0, 1.0))
    wide = TemplateLawer([0.0], [1.0], replace(settings, alpha0=0.0), sigma_init=[10.0])
    wide.fit(*data())
    wide.fit_policy()
    many = wide.sample(np.tile([[9.0, 9.0]], (200, 1)), np.random.default_rng(8))
    assert many.min() == 0.0 and many.max() == 1.0  # sigma 10 at the prior: both clips hit


def test_exploration_activations_use_the_settings() -> None:
    # u_exp: N_opt steps of eq. (7.8) for eta_exp on the last problem (advantages
    # Q^p - V^p, kernel), with the settings' start, lambda, M_opt, step size and rule; each
    # setting changes u_exp on these data (the rules differ from the uniform start only)
    ones = replace(BASE, n_opt=20, m_opt=10, eta_exp=4.0, lam=0.1, max_step=0.05, start="ones")
    raw = replace(ones, start="uniform", step_rule="raw")
    def reference(st: TemplateLawerSettings) -> tuple[np.ndarray, np.ndarray]:
        """The model's u_exp and the reference on its problem, after fitting with ``st``."""
        m = fitted(st)
        f = m.fitted
        assert f is not None
        problem = make_problem(f.q_values, f.values, f.kernel)
        u0 = initial_activations(problem.kernel, st.eta_exp, st.start)
        ref = optimize_activations(u0, lambda _u: problem, st.eta_exp, st.lam, st.n_opt,
                                   st.m_opt, st.max_step, rule=st.step_rule)[0]
        m.fit_policy()
        return m.fitted.exploration, ref  # type: ignore[union-attr]

    for st in (ones, raw):
        got, ref = reference(st)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    for st, other in ((ones, replace(ones, start="uniform")), (ones, replace(ones, max_step=0.01)),
                      (raw, replace(raw, step_rule="projected"))):
        assert np.max(np.abs(reference(st)[1] - reference(other)[1])) > 0.1


def test_activation_ascent_uses_the_settings() -> None:
    # u: N_opt steps of eq. (7.8) for eta = 1, the problem refreshed every M_opt steps with
    # V^p refitted with the current u (Gaussian kernel: no tree refits), with the settings'
    # lambda, step size and rule
    s, w, y = data()
    st = replace(BASE, n_opt=20, m_opt=10, lam=0.1, max_step=0.05, step_rule="raw")
    f = fitted(st).fitted
    assert f is not None
    kernel = sparse.csr_matrix(gauss(s, s))

    def refresh(u: np.ndarray) -> object:
        return make_problem(f.q_values, reference_v(s, s, f.regressed, u), kernel)

    u0 = initial_activations(kernel, 1.0, "uniform")
    ref = optimize_activations(u0, refresh, 1.0, 0.1, 20, 10, 0.05, rule="raw")[0]  # type: ignore[arg-type]
    np.testing.assert_allclose(f.activations, ref, rtol=0, atol=1e-12)
    for other in ({"max_step": 0.01}, {"rule": "projected"}, {"eta": 2.0}):
        kw = {"eta": 1.0, "lam": 0.1, "n_opt": 20, "m_opt": 10, "max_step": 0.05, "rule": "raw"}
        kw.update(other)
        alt = optimize_activations(u0, refresh, **kw)[0]  # type: ignore[arg-type]
        assert np.max(np.abs(alt - ref)) > 1e-3


def test_warm_start_continues_the_ascent() -> None:
    # two fits of 20 steps on the same data continue one ascent: 40 steps from the start
    # (20 is a multiple of M_opt = 10, so the refreshes fall on the same steps); without the
    # warm start the second fit repeats the first
    twenty, forty = replace(BASE, n_opt=20), replace(BASE, n_opt=40)
    warm = fitted(twenty)
    first = warm.fitted
    warm.fit(*data())
    once = fitted(forty).fitted
    assert first is not None and warm.fitted is not None and once is not None
    np.testing.assert_allclose(warm.fitted.activations, once.activations, rtol=0, atol=1e-12)
    assert np.max(np.abs(first.activations - once.activations)) > 1e-3
    cold = fitted(replace(twenty, warm_start=False))
    again = cold.fitted
    cold.fit(*data())
    assert again is not None and cold.fitted is not None
    np.testing.assert_array_equal(cold.fitted.activations, again.activations)
    # other data: no warm start (the activations of a fresh fit on those data)
    other = data(seed=6)
    warm.fit(*other)
    fresh = TemplateLawer([0.0], [1.0], twenty)
    fresh.fit(*other)
    np.testing.assert_array_equal(warm.fitted.activations, fresh.fitted.activations)  # type: ignore[union-attr]


def test_settings_defaults_and_messages_in_full() -> None:
    st = TemplateLawerSettings()
    assert (st.kernel, st.state_metric, st.param_metric) == ("tree", (30.0, 3.0), (1.0,))
    assert (st.lam, st.eta_exp, st.n_opt, st.m_opt, st.max_step) == (0.025, 20.0, 1000, 100,
                                                                      0.01)
    assert (st.n_trees, st.k_split, st.n_min, st.tree_backend) == (80, 20, 7, "compiled")
    assert (st.alpha0, st.bound_value, st.value_targets, st.advantage_q) == (3.0, True,
                                                                             "fitted", "fitted")
    assert (st.unsupported, st.start, st.step_rule, st.warm_start, st.seed) == (
        "extrapolate", "uniform", "projected", True, 0)
    TemplateLawerSettings(lam=0.0, alpha0=0.0, n_opt=0, m_opt=1, eta_exp=0.5)  # valid
    for field, valid in (("kernel", "gauss, tree"), ("value_targets", "fitted, targets"),
                         ("advantage_q", "fitted, targets"),
                         ("unsupported", "extrapolate, worst"), ("start", "ones, uniform"),
                         ("step_rule", "projected, raw")):
        kind = {"kernel": "state kernel", "value_targets": "value target",
                "advantage_q": "advantage Q reading", "unsupported": "unsupported value",
                "start": "activation start", "step_rule": "step rule"}[field]
        with pytest.raises(UnknownNameError, match=rf"^unknown {kind} 'x'; valid {kind} names: "
                                                   rf"{valid}$"):
            TemplateLawerSettings(**{field: "x"})  # type: ignore[arg-type]
    for lam, eta, step, alpha0 in ((-1e-9, 20.0, 0.01, 3.0), (0.025, 0.0, 0.01, 3.0),
                                   (0.025, 20.0, 0.0, 3.0), (0.025, 20.0, 0.01, -1.0)):
        with pytest.raises(ConfigError, match=rf"^need lambda >= 0, eta_exp > 0, max_step > 0, "
                                              rf"alpha0 >= 0; got {lam}, {eta}, {step}, "
                                              rf"{alpha0}$"):
            TemplateLawerSettings(lam=lam, eta_exp=eta, max_step=step, alpha0=alpha0)
    for n_opt, m_opt in ((-1, 100), (10, 0)):
        with pytest.raises(ConfigError, match=rf"^need N_opt >= 0 and M_opt >= 1, got {n_opt}, "
                                              rf"{m_opt}$"):
            TemplateLawerSettings(n_opt=n_opt, m_opt=m_opt)
    for metrics in ({"state_metric": (30.0, 0.0)}, {"param_metric": (-1.0,)}):
        with pytest.raises(ConfigError, match=r"^kernel metrics must be > 0$"):
            TemplateLawerSettings(**metrics)


def test_model_defaults_and_messages_in_full() -> None:
    model = TemplateLawer([0.0, 2.0], [2.0, 6.0], replace(BASE, param_metric=(1.0, 1.0)))
    np.testing.assert_array_equal(model.mean_init, [1.0, 4.0])
    np.testing.assert_array_equal(model.sigma_init, [0.5, 1.0])
    given = TemplateLawer([0.0], [1.0], BASE, mean_init=[0.2], sigma_init=[0.3])
    np.testing.assert_array_equal(given.distribution(np.zeros(2))[0], [[0.2]])  # 1 state
    np.testing.assert_array_equal(given.distribution(np.zeros((3, 2)))[1], [[0.3]] * 3)
    with pytest.raises(ShapeError, match=r"^mean_init must have shape \(1,\), got shape "
                                         r"\(2,\)$"):
        TemplateLawer([0.0], [1.0], BASE, mean_init=[0.2, 0.2])
    with pytest.raises(ShapeError, match=r"^sigma_init must have shape \(1,\), got shape "
                                         r"\(2,\)$"):
        TemplateLawer([0.0], [1.0], BASE, sigma_init=[0.2, 0.2])
    with pytest.raises(ConfigError, match=r"^param_metric needs 2 entries \(one per parameter\), "
                                          r"got \(2\.0,\)$"):
        TemplateLawer([0.0, 0.0], [1.0, 1.0], BASE)
    with pytest.raises(BoundsError, match=r"^template parameters: lower bound 1 > upper bound 0 "):
        TemplateLawer([1.0], [0.0], BASE)
    with pytest.raises(ConfigError, match=r"^the template model has no data: fit it first$"):
        given.fit_policy()
    s, w, y = data()
    with pytest.raises(ConfigError, match=r"^a template model needs at least one sample$"):
        given.fit(np.zeros((0, 2)), np.zeros((0, 1)), np.zeros(0))
    with pytest.raises(ConfigError, match=r"^state_metric has 2 entries, the states 3$"):
        given.fit(np.zeros((2, 3)), np.zeros((2, 1)), np.zeros(2))
    bad = w.copy()
    bad[4, 0], bad[7, 0] = -0.25, 1.5
    with pytest.raises(BoundsError, match=r"^template parameters of sample 4 \(\[-0\.25\]\) lie "
                                          r"outside the box \[\[0\.0\], \[1\.0\]\]$"):
        given.fit(s, bad, y)
    bad[4, 0] = 0.5
    with pytest.raises(BoundsError, match=r"^template parameters of sample 7 "):
        given.fit(s, bad, y)
    edge = w.copy()
    edge[0, 0], edge[1, 0] = 0.0, 1.0  # on the box: valid
    given.fit(s, edge, y)
    with pytest.raises(ShapeError, match=r"^template parameters must have shape \(30, 1\), got "
                                         r"shape \(30, 2\)$"):
        given.fit(s, np.zeros((30, 2)), y)
    with pytest.raises(ShapeError, match=r"^targets must have shape \(30,\), got shape "
                                         r"\(29,\)$"):
        given.fit(s, w, y[:29])
    with pytest.raises(ShapeError, match=r"^template states must have shape \(any, 2\), got "
                                         r"shape \(1, 3\)$"):
        given.greedy(np.zeros((1, 3)))
    with pytest.raises(ShapeError, match=r"^template states must have shape \(any, any\), "
                                         r"got shape \(30,\)$"):
        given.fit(s[:, 0], w, y)


def test_value_fallback_is_the_weighted_mean_for_weights_summing_to_at_most_one() -> None:
    """Where no sample is near, ``V^p`` is ``sum u y / sum u`` for any ``sum u > 0``, else mean y.

    Called on ``_value_fit`` directly: the ascent's activations sum to more than 1 (the
    ``eta = 1`` target of eq. (7.8)), so a fit cannot produce ``sum u`` in (0, 1]. Activations
    (0.25, 0.5), targets (1, 4): ``(0.25 + 2) / 0.75 = 3`` (the plain mean would be 2.5); with
    every activation 0 the plain mean 2.5. Exact in floating point, no randomness.
    """
    s = np.array([[0.0, 0.0], [0.5, 0.5]])
    y, queries = np.array([1.0, 4.0]), np.array([[9.0, 9.0], [-9.0, 9.0]])
    empty = sparse.csr_matrix((2, 2))  # no kernel weight between the queries and the data
    for bound in (True, False):
        model = TemplateLawer([0.0], [1.0], replace(BASE, bound_value=bound))
        for u, expected in ((np.array([0.25, 0.5]), 3.0), (np.array([0.5, 0.5]), 2.5),
                            (np.array([1.5, 0.5]), 1.75), (np.zeros(2), 2.5)):
            v = model._value_fit(empty, s, y, u, queries)
            np.testing.assert_array_equal(v, [expected, expected])
