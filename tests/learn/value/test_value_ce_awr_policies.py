"""CE-FQI, the AWR policy of eq. (4.17), the Gaussian policy and the tabular value model by hand.

Mutation-testing survivors of ``ce_fqi.py``, ``awr_policy.py``, ``policies.py``,
``tabular_value.py`` and ``advantages.state_index``. Truths: tiny MDPs whose tables and maxima are
counted by hand, eq. (4.17) summed by brute force over the ``k`` nearest states, generators
copied before the call (the same draws), and every error message in full.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from exact_message import full

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression import (
    ExtraTreesRegression,
    LwrRegression,
    MlpRegression,
    TabularRegressor,
)
from ocskills.learn.regression.lwr import build_index, lwr_predict, neighbour_weights
from ocskills.learn.value import Transitions
from ocskills.learn.value.advantages import state_index
from ocskills.learn.value.awr_policy import AwrPolicyModel, fit_awr_policy
from ocskills.learn.value.ce_fqi import GreedyFqi, ZeroFunction, ce_fqi, ce_lwr, ce_net, ce_tree
from ocskills.learn.value.greedy import CrossEntropyMax, FiniteMax
from ocskills.learn.value.policies import GaussianPolicy
from ocskills.learn.value.tabular_value import TabularValue

# -- GreedyFqi / ce_fqi -------------------------------------------------------------------------

def two_state_fqi(**options: object) -> tuple[GreedyFqi, Transitions, np.ndarray]:
    """States {0, 1}, actions {-1, 1}; targets 1, 3 at s = 0 and 5, 2 at s = 1 (by hand:
    ``max_a Q(0, a) = 3`` at ``a = 1``, ``max_a Q(1, a) = 5`` at ``a = -1``)."""
    fqi = GreedyFqi(1, [-1.0], [1.0], TabularRegressor(), FiniteMax(np.array([[-1.0], [1.0]])),
                    **options)  # type: ignore[arg-type]
    s = np.array([[0.0], [0.0], [1.0], [1.0]])
    a = np.array([[-1.0], [1.0], [-1.0], [1.0]])
    data = Transitions.flat(s, a, np.zeros(4), np.array([[1.0], [0.0], [1.0], [0.0]]))
    return fqi, data, np.array([1.0, 3.0, 5.0, 2.0])


def test_iterate_fits_q_and_returns_the_greedy_values() -> None:
    fqi, data, targets = two_state_fqi()
    assert isinstance(fqi.q, ZeroFunction)
    np.testing.assert_array_equal(fqi.q.predict(np.ones((3, 2))), np.zeros(3))
    v = fqi.iterate(data, targets)
    np.testing.assert_array_equal(v, [5.0, 3.0, 5.0, 3.0])  # V(s'_i) for s' = 1, 0, 1, 0
    np.testing.assert_array_equal(fqi.q.predict(data.state_actions), targets)
    np.testing.assert_array_equal(fqi.greedy_actions(np.array([[0.0], [1.0]])), [[1.0], [-1.0]])
    fqi.improve(data)  # nothing to build: the greedy actions stay
    np.testing.assert_array_equal(fqi.greedy_actions(np.array([[1.0]])), [[-1.0]])


def test_policy_adds_the_exploration_noise_to_the_greedy_action() -> None:
    """Exploration std 0.25: the exploring action is ``clip(a* + 0.25 eps)`` with ``eps`` from
    the learner's generator; the greedy policy is ``a*`` (clipped to [-1, 1])."""
    fqi, data, targets = two_state_fqi(exploration_std=0.25, seed=3)
    fqi.iterate(data, targets)
    x = np.array([[0.0], [1.0], [0.0]])
    rng = copy.deepcopy(fqi.rng)
    pol = fqi.policy(lambda s: s, explore=True)
    assert isinstance(pol, GaussianPolicy) and pol.explore and pol.rng is fqi.rng
    np.testing.assert_array_equal(pol.lower, [-1.0])
    np.testing.assert_array_equal(pol.upper, [1.0])
    np.testing.assert_array_equal(pol.std(x), np.full((3, 1), 0.25))
    eps = rng.standard_normal((3, 1))
    expected = np.clip(np.array([[1.0], [-1.0], [1.0]]) + 0.25 * eps, -1.0, 1.0)
    np.testing.assert_array_equal(pol.act_batch(x), expected)
    greedy = fqi.policy(lambda s: s, explore=False)
    assert not greedy.explore and greedy.rng is not fqi.rng
    np.testing.assert_array_equal(greedy.act_batch(x), [[1.0], [-1.0], [1.0]])


def test_ce_greedy_actions_draw_from_the_given_or_own_generator() -> None:
    """CE draws: ``rng=None`` uses the learner's generator, a given one is used instead; the
    greedy policy's CE draws come from its own seed-0 generator (two such policies agree)."""
    fqi = ce_fqi(1, [-2.0], [2.0], TabularRegressor(default=0.0), seed=4)
    z = np.array([[0.0, -1.0], [0.0, 1.5], [1.0, 0.5], [1.0, -2.0]])
    fqi.q = TabularRegressor(default=-10.0).fit(z, np.array([1.0, 2.0, 4.0, 3.0]))
    s = np.array([[0.0], [1.0]])
    ce = CrossEntropyMax(np.array([-2.0]), np.array([2.0]))
    own = ce.maximize(fqi.q, s, copy.deepcopy(fqi.rng)).actions
    np.testing.assert_array_equal(fqi.greedy_actions(s), own)
    given = ce.maximize(fqi.q, s, np.random.default_rng(9)).actions
    np.testing.assert_array_equal(fqi.greedy_actions(s, np.random.default_rng(9)), given)
    zero = ce.maximize(fqi.q, s, np.random.default_rng(0)).actions
    p1, p2 = fqi.policy(lambda x: x, False), fqi.policy(lambda x: x, False)
    np.testing.assert_array_equal(p1.act_batch(s), np.clip(zero, -2.0, 2.0))
    np.testing.assert_array_equal(p2.act_batch(s), np.clip(zero, -2.0, 2.0))  # p2's own draws
    assert np.max(np.abs(own - zero)) > 1e-3 and np.max(np.abs(given - zero)) > 1e-3


def test_ce_iterate_maximizes_with_the_learners_generator() -> None:
    fqi = ce_fqi(1, [-2.0], [2.0], TabularRegressor(default=-1.0), seed=8)
    s = np.array([[0.0], [0.0], [1.0]])
    a = np.array([[-1.0], [1.0], [0.5]])
    data = Transitions.flat(s, a, np.zeros(3), np.array([[1.0], [0.0], [0.0]]))
    rng = copy.deepcopy(fqi.rng)
    v = fqi.iterate(data, np.array([1.0, 2.0, 3.0]))
    ce = CrossEntropyMax(np.array([-2.0]), np.array([2.0]))
    np.testing.assert_array_equal(v, ce.maximize(fqi.q, data.next_states, rng).values)


def test_greedy_fqi_defaults_and_messages() -> None:
    fqi, _, _ = two_state_fqi()
    assert (fqi.exploration_std, fqi.gamma, fqi.iterations) == (1.0, 0.99, 50)
    assert two_state_fqi(exploration_std=0.0)[0].exploration_std == 0.0
    for bad in (-0.5, np.inf, np.nan):
        with pytest.raises(ConfigError, match=full(f"exploration_std must be >= 0, got {bad}")):
            two_state_fqi(exploration_std=bad)
    with pytest.raises(ConfigError, match=full(
            "greedy operator works on 2-D actions, the bounds are 1-D")):
        GreedyFqi(1, [-1.0], [1.0], TabularRegressor(), FiniteMax(np.zeros((3, 2))))


def test_ce_baselines_have_the_thesis_settings() -> None:
    """ch. 4.5: CE-Tree extra-trees (seeded), CE-Net the 2 x 10 MLP (seeded), CE-LWR LWR on the
    state-action metric; all with the CE greedy operator on the bounds; options pass through."""
    lo, hi = [-1.0, -3.0], [1.0, 3.0]
    tree = ce_tree(2, lo, hi, seed=3, gamma=0.5, iterations=4, exploration_std=0.1)
    assert tree.regressor == ExtraTreesRegression(seed=3)
    assert (tree.gamma, tree.iterations, tree.exploration_std) == (0.5, 4, 0.1)
    assert tree.rng.random() == np.random.default_rng(3).random()
    ce = tree.greedy
    assert isinstance(ce, CrossEntropyMax)
    np.testing.assert_array_equal(ce.lower, lo)
    np.testing.assert_array_equal(ce.upper, hi)
    ref = CrossEntropyMax(np.array(lo), np.array(hi))
    assert (ce.n_samples, ce.elite_fraction, ce.iterations) == (
        ref.n_samples, ref.elite_fraction, ref.iterations)
    net = ce_net(2, lo, hi, seed=5, gamma=0.7, iterations=2)
    assert net.regressor == MlpRegression(seed=5)
    assert (net.gamma, net.iterations) == (0.7, 2)
    assert net.rng.random() == np.random.default_rng(5).random()
    lwr = ce_lwr(2, lo, hi, [1.0, 2.0, 8.0, 0.5], seed=6, exploration_std=0.4)
    assert lwr.exploration_std == 0.4
    assert isinstance(lwr.regressor, LwrRegression)
    np.testing.assert_array_equal(lwr.regressor.metric, [1.0, 2.0, 8.0, 0.5])
    assert lwr.rng.random() == np.random.default_rng(6).random()
    for default in (ce_tree(2, lo, hi), ce_net(2, lo, hi), ce_lwr(2, lo, hi, np.ones(4))):
        assert default.rng.random() == np.random.default_rng(0).random()
    assert ce_tree(2, lo, hi).regressor == ExtraTreesRegression(seed=0)
    assert ce_net(2, lo, hi).regressor == MlpRegression(seed=0)
    plain = ce_fqi(2, lo, hi, TabularRegressor())
    assert (plain.gamma, plain.iterations, plain.exploration_std) == (0.99, 50, 1.0)


# -- AWR policy, eq. (4.17) ------------------------------------------------------------------------

def brute_variance(s: np.ndarray, q: np.ndarray, h: float, k: int, u: np.ndarray,
                   r: np.ndarray, sigma0: np.ndarray, alpha0: float) -> np.ndarray:
    """Eq. (4.17) over the ``k`` nearest data states of each query (kernel exp(-|ds / h|^2 / 2))."""
    out = np.empty((q.shape[0], r.shape[1]))
    for j, qj in enumerate(q):
        d2 = np.sum(((s - qj) / h) ** 2, axis=1)
        near = np.argsort(d2, kind="stable")[:k]
        w = np.exp(-0.5 * d2[near]) * u[near]
        out[j] = (sigma0**2 * alpha0 + w @ r[near]) / (alpha0 + w.sum())
    return out


def test_awr_policy_is_eq_4_17_by_brute_force() -> None:
    """Seed 17: 14 states in [0, 1], 2-D actions, weights in [0.2, 2]; ``k = 5``, ridge 0.05,
    ``alpha_0 = 1.5``; the mean is weighted LWR of the actions (the direct call, bit for bit),
    the variance eq. (4.17) (1e-12 relative)."""
    rng = np.random.default_rng(17)
    s = rng.uniform(0.0, 1.0, (14, 1))
    a = np.column_stack([np.sin(4.0 * s[:, 0]), s[:, 0] ** 2]) + 0.1 * rng.standard_normal((14, 2))
    u = rng.uniform(0.2, 2.0, 14)
    h, sigma0 = np.array([0.2]), np.array([0.5, 2.0])
    model = fit_awr_policy(s, a, u, h, sigma0, alpha0=1.5, neighbours=5, ridge=0.05)
    index = build_index(s, a, h, u)
    mu = lwr_predict(index, s, k=5, ridge=0.05).value
    np.testing.assert_array_equal(model.residuals, (a - mu) ** 2)
    np.testing.assert_array_equal(model.weights, u)
    assert (model.alpha0, model.neighbours, model.ridge) == (1.5, 5, 0.05)
    assert model.sigma_init.dtype == np.float64
    q = np.array([[0.1], [0.55], [0.97]])
    np.testing.assert_array_equal(model.mean(q), lwr_predict(index, q, k=5, ridge=0.05).value)
    var = brute_variance(s, q, 0.2, 5, u, (a - mu) ** 2, sigma0, 1.5)
    np.testing.assert_allclose(model.std(q) ** 2, var, rtol=1e-12)
    # the neighbour sets passed in give the same fit
    near = neighbour_weights(index, s / h, k=5)
    again = fit_awr_policy(s, a, u, h, sigma0, alpha0=1.5, neighbours=5, ridge=0.05, near=near)
    assert again.residuals is not None and model.residuals is not None
    np.testing.assert_allclose(again.residuals, model.residuals, rtol=1e-12, atol=1e-15)
    # the default alpha_0 = 3 and ridge: against the explicit values
    d = fit_awr_policy(s, a, u, h, [1, 2])  # type: ignore[arg-type]  # ints: converted
    e = fit_awr_policy(s, a, u, h, np.array([1.0, 2.0]), alpha0=3.0, neighbours=None,
                       ridge=1e-3)
    np.testing.assert_array_equal(d.std(q), e.std(q))
    np.testing.assert_array_equal(d.mean(q), e.mean(q))
    assert d.alpha0 == 3.0 and d.neighbours is None and d.sigma_init.dtype == np.float64


def test_awr_policy_before_data_is_the_initial_exploration() -> None:
    m = AwrPolicyModel(np.array([0.5, 2.0]), 3.0)
    q = np.zeros((4, 1))
    np.testing.assert_array_equal(m.mean(q), np.zeros((4, 2)))
    np.testing.assert_array_equal(m.std(q), np.tile([0.5, 2.0], (4, 1)))
    assert m.neighbours is None and m.ridge == 1e-3
    # a mean without residuals (no variance data): the initial exploration
    s = np.array([[0.0], [1.0]])
    half = AwrPolicyModel(np.array([0.5, 2.0]), 3.0, build_index(s, np.ones((2, 2)), 1.0))
    np.testing.assert_array_equal(half.std(q), np.tile([0.5, 2.0], (4, 1)))


# -- GaussianPolicy --------------------------------------------------------------------------------

def test_gaussian_policy_acts_with_clipped_noise() -> None:
    """``a = clip(mu(obs(x)) + sigma(obs(x)) eps)`` with ``eps`` from the given generator
    (seed 21, copied); the greedy policy draws nothing; ``act`` is one row of ``act_batch``."""
    pol = GaussianPolicy(
        mean=lambda s: np.column_stack([s[:, 0], -s[:, 0]]),
        std=lambda s: np.column_stack([np.full(s.shape[0], 0.5), s[:, 0]]),
        observe=lambda x: 2.0 * x[:, 1:],
        lower=np.array([-1.0, -1.5]), upper=np.array([1.0, 0.25]),
        rng=np.random.default_rng(21),
    )
    x = np.array([[9.0, 0.1], [9.0, 0.3], [9.0, -0.6]])
    ref = np.random.default_rng(21)
    s = 2.0 * x[:, 1]
    eps = ref.standard_normal((3, 2))
    raw = np.column_stack([s + 0.5 * eps[:, 0], -s + s * eps[:, 1]])
    np.testing.assert_array_equal(pol.act_batch(x), np.clip(raw, [-1.0, -1.5], [1.0, 0.25]))
    g = pol.greedy()
    assert g.explore is False and pol.explore
    state = copy.deepcopy(pol.rng.bit_generator.state)
    np.testing.assert_array_equal(g.act_batch(x), np.clip(np.column_stack([s, -s]),
                                                          [-1.0, -1.5], [1.0, 0.25]))
    assert pol.rng.bit_generator.state == state  # no draws without exploration
    eps1 = copy.deepcopy(pol.rng).standard_normal((1, 2))
    a1 = pol.act(x[0], 7)
    np.testing.assert_array_equal(a1, np.clip([0.2 + 0.5 * eps1[0, 0], -0.2 + 0.2 * eps1[0, 1]],
                                              [-1.0, -1.5], [1.0, 0.25]))
    assert a1.shape == (2,)
    np.testing.assert_array_equal(g.act(np.array([1.0, 0.1]), 0), [0.2, -0.2])
    with pytest.raises(ShapeError, match=full("states must have shape (any, any), got shape (2,)")):
        pol.act_batch(np.zeros(2))
    ints = GaussianPolicy(lambda s: np.ones((s.shape[0], 1), dtype=np.int64), pol.std,
                          lambda x: x, np.array([0.0]), np.array([0.5]), pol.rng, False)
    a = ints.act_batch(np.zeros((2, 1)))
    assert a.dtype == np.float64  # the mean is converted before clipping
    np.testing.assert_array_equal(a, [[0.5], [0.5]])


# -- TabularValue -------------------------------------------------------------------------------

def test_tabular_value_is_the_max_over_seen_parameters() -> None:
    """2-D states, 2-D parameters; Q is the mean target per pair, V the max over the parameters
    seen at the state (by hand), -inf and NaN at an unseen state."""
    s = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]])
    w = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 2.0], [0.0, 0.0], [5.0, 1.0]])
    y = np.array([4.0, 2.0, 2.5, -1.0, -3.0])
    tv = TabularValue()
    tv.fit(s, w, y)
    v, p = tv.greedy(np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.0, 0.0]]))
    # (0, 1): Q = mean(4, 2) = 3 at w = (0, 0), 2.5 at (1, 2) -> 3; (1, 0): -1 at (0, 0)
    np.testing.assert_array_equal(v, [-1.0, 3.0, -np.inf, -np.inf])
    np.testing.assert_array_equal(p[:2], [[0.0, 0.0], [0.0, 0.0]])
    assert p.shape == (4, 2) and np.all(np.isnan(p[2:]))
    tv.fit(s, w, -y)  # refit: (0, 1) -> -2.5 at (1, 2); (1, 0) -> 3 at (5, 1)
    v, p = tv.greedy(np.array([[0.0, 1.0], [1.0, 0.0]]))
    np.testing.assert_array_equal(v, [-2.5, 3.0])
    np.testing.assert_array_equal(p, [[1.0, 2.0], [5.0, 1.0]])


def test_tabular_value_messages() -> None:
    tv = TabularValue()
    with pytest.raises(ConfigError, match=full(
            "the tabular value model has no data: fit it first")):
        tv.greedy(np.zeros((1, 1)))
    with pytest.raises(ShapeError, match=full("states must have shape (any, any), got shape (3,)")):
        tv.fit(np.zeros(3), np.zeros((3, 1)), np.zeros(3))
    with pytest.raises(ShapeError,
                       match=full("actions must have shape (3, any), got shape (2, 1)")):
        tv.fit(np.zeros((3, 1)), np.zeros((2, 1)), np.zeros(3))
    tv.fit(np.zeros((3, 2)), np.zeros((3, 1)), np.zeros(3))
    with pytest.raises(ShapeError, match=full("states must have shape (any, 2), got shape (1, 3)")):
        tv.greedy(np.zeros((1, 3)))


# -- state_index -----------------------------------------------------------------------------

def test_state_index_is_the_index_without_targets() -> None:
    s = np.array([[0.0, 1.0], [2.0, -1.0], [1.0, 1.0]])
    h = np.array([0.5, 2.0])
    idx = state_index(s, h)
    ref = build_index(s, np.zeros((3, 1)), h)
    np.testing.assert_array_equal(idx.scaled_inputs, ref.scaled_inputs)
    np.testing.assert_array_equal(idx.targets, np.zeros((4, 1)))
    np.testing.assert_array_equal(idx.bandwidth, h)
    np.testing.assert_array_equal(idx.prior.offset, [0.0])
    np.testing.assert_array_equal(idx.prior.jacobian, np.zeros((1, 2)))
    assert idx.sample_weights is None and idx.n_samples == 3
