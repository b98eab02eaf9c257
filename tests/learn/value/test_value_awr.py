"""AWR and LAWER: weighted regression in closed form, V -> max Q as tau grows, eq. (4.17)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.learn.regression import TabularRegressor
from ocskills.learn.regression.lwr import metric_bandwidth
from ocskills.learn.value import AwrFqi, Lawer, Transitions, fit_awr_policy
from ocskills.learn.value.advantages import advantage_statistics, state_index


def bandit(rewards: np.ndarray, actions: np.ndarray) -> Transitions:
    n = rewards.shape[0]
    return Transitions.flat(np.zeros((n, 1)), actions[:, None], rewards, np.zeros((n, 1)),
                            np.ones(n, bool))


@pytest.mark.parametrize("tau", [0.0, 0.5, 3.0])
def test_awr_value_is_the_closed_form_weighted_mean(tau: float) -> None:
    """One state, terminal transitions: Q = r, V_0 = 0, so A = r and V_1 = sum u r / sum u."""
    rng = np.random.default_rng(0)
    r = rng.standard_normal(12)
    learner = AwrFqi(1, [-1.0], [1.0], [1.0], TabularRegressor(), TabularRegressor(), tau,
                     iterations=1)
    learner.add(bandit(r, np.linspace(-1, 1, 12)))
    learner.fit()
    u = np.exp(tau * (r - r.mean()) / r.std())  # eq. (4.13) with m_A, sigma_A of eq. (4.14)
    np.testing.assert_allclose(learner.weights, u, rtol=1e-12)
    v = learner.v.predict(np.zeros((1, 1)))
    np.testing.assert_allclose(v, [np.sum(u * r) / np.sum(u)], rtol=1e-12)


def test_weighted_lwr_value_matches_eq_4_16() -> None:
    """LAWER's V(s) = s~ (S^T U S)^-1 S^T U Q at a query, U = diag(w_i(s) u_i) (ridge ~ 0)."""
    rng = np.random.default_rng(1)
    s = rng.uniform(-1, 1, (40, 2))
    qv = rng.standard_normal(40)
    u = rng.uniform(0.1, 2.0, 40)
    D = np.array([2.0, 0.5])
    from ocskills.learn.regression import LwrRegression

    f = LwrRegression(D, neighbours=40, ridge=1e-12).fit(s, qv, u)
    query = np.array([[0.2, -0.3]])
    w = np.exp(-np.sum((s - query) ** 2 * D, axis=1)) * u
    S = np.hstack([np.ones((40, 1)), s])
    coef = np.linalg.solve(S.T @ (w[:, None] * S), S.T @ (w * qv))
    # ridge 1e-12 against weights of order 10: relative bias ~1e-12; tolerance 1e-9
    np.testing.assert_allclose(f.predict(query), [np.array([1.0, *query[0]]) @ coef], rtol=1e-9)


def quadratic_toy(tau: float) -> np.ndarray:
    """States -1, 0, 1 (far apart for D = 100); Q(s, a) = s - (a - s/2)^2 on a grid of a."""
    a = np.linspace(-1, 1, 41)
    states = np.repeat([-1.0, 0.0, 1.0], a.size)
    acts = np.tile(a, 3)
    q = states - (acts - states / 2) ** 2
    data = Transitions.flat(states[:, None], acts[:, None], q, states[:, None])
    lawer = Lawer(1, [-1.0], [1.0], D=[100.0], D_A=[50.0], tau=tau, gamma=0.0, iterations=1,
                  neighbours=41)
    lawer.add(data)
    return lawer.fit().next_values.reshape(3, 41)[:, 0]  # V_1 at the three states


def test_lawer_value_tends_to_the_max_of_q_as_the_policy_gets_greedy() -> None:
    v_max = np.array([-1.0, 0.0, 1.0])  # max_a Q(s, a) = s
    mean_q = v_max - np.mean((np.linspace(-1, 1, 41)[None, :] - v_max[:, None] / 2) ** 2, axis=1)
    taus = (0.0, 1.0, 4.0, 40.0, 100.0)
    errs = [np.max(np.abs(quadratic_toy(tau) - v_max)) for tau in taus]
    # tau = 0: uniform weights, V = the mean of Q over the actions; the LWR ridge 1e-3 against
    # a weight sum of 41 biases it by ~1e-5
    np.testing.assert_allclose(quadratic_toy(0.0), mean_q, atol=2e-5)
    assert errs[0] > errs[1] > errs[2] > errs[3] > errs[4]
    # the soft-max over a quadratic Q is a Gaussian of variance ~ 1 / tau: V - max Q = O(1 / tau)
    assert errs[4] < 4e-3
    np.testing.assert_allclose(errs[3] * 40.0, errs[4] * 100.0, rtol=0.1)
    assert np.all(quadratic_toy(100.0) <= v_max + 1e-12)  # bounded by the local max of Q


def test_advantage_statistics_two_readings() -> None:
    """Two far-apart clusters: m_A and sigma_A are the per-cluster mean and std."""
    s = np.repeat([[0.0], [10.0]], 4, axis=0)
    adv = np.array([1.0, 2.0, 3.0, 4.0, -1.0, -1.0, 1.0, 1.0])
    idx = state_index(s, metric_bandwidth([1.0]))
    for center in ("own", "query"):
        m, sd = advantage_statistics(idx, adv, center)
        np.testing.assert_allclose(m, np.repeat([2.5, 0.0], 4), atol=1e-12)
        np.testing.assert_allclose(sd, np.repeat([np.std(adv[:4]), 1.0], 4), atol=1e-12)
    with pytest.raises(UnknownNameError, match=r"unknown variance center"):
        advantage_statistics(idx, adv, "median")


def test_policy_variance_eq_4_17() -> None:
    """One cluster: sigma^2 = (sigma_init^2 alpha0 + sum u (a - mu)^2) / (alpha0 + sum u)."""
    rng = np.random.default_rng(2)
    s = np.zeros((10, 1))
    a = rng.standard_normal((10, 1))
    u = rng.uniform(0.5, 1.5, 10)
    model = fit_awr_policy(s, a, u, metric_bandwidth([1.0]), np.array([2.0]), alpha0=3.0,
                           ridge=1e-12)
    mu = np.sum(u * a[:, 0]) / u.sum()  # weighted LWR of a constant state: the weighted mean
    np.testing.assert_allclose(model.mean(np.zeros((1, 1))), [[mu]], rtol=1e-9)
    var = (4.0 * 3.0 + np.sum(u * (a[:, 0] - mu) ** 2)) / (3.0 + u.sum())
    np.testing.assert_allclose(model.std(np.zeros((1, 1))), [[np.sqrt(var)]], rtol=1e-9)
    far = model.std(np.array([[100.0]]))  # no data: the initial exploration
    np.testing.assert_allclose(far, [[2.0]], rtol=1e-15)


def test_lawer_errors() -> None:
    with pytest.raises(ConfigError, match="positive definite"):
        Lawer(2, [-1.0], [1.0], D=[30.0, -3.0], D_A=[2.0])
    with pytest.raises(ConfigError, match="diagonal"):
        Lawer(2, [-1.0], [1.0], D=[[30.0, 1.0], [1.0, 3.0]], D_A=[2.0])
    with pytest.raises(ShapeError, match="D_A"):
        Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0, 2.0])  # wrong action dimension
    with pytest.raises(ConfigError, match="tau"):
        Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0], tau=-1.0)
    with pytest.raises(UnknownNameError, match=r"unknown value target"):
        Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0], value_targets="best")
    with pytest.raises(ConfigError, match="empty"):
        Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0]).fit()
