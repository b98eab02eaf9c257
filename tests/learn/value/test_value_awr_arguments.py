"""AWR-FQI (Algorithm 1) and LAWER step by step against hand computations, and their arguments."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError, UnknownNameError
from ocskills.learn.regression import TabularRegressor
from ocskills.learn.regression.lwr import metric_bandwidth
from ocskills.learn.value import AwrFqi, Lawer, Transitions
from ocskills.learn.value.advantages import state_index, value_bound
from ocskills.learn.value.lawer import metric_diagonal

D = 2.0  # state kernel w = exp(-D (s - s')^2): the states 0 and 0.5 see each other (w = 0.61)


class Constant:
    """A 'regressor' whose fit predicts ``c`` everywhere (makes the bound of ch. 4.4.1 act)."""

    def __init__(self, c: float) -> None:
        self.c = c

    def fit(self, inputs: np.ndarray, targets: np.ndarray,
            sample_weight: np.ndarray | None = None) -> Constant:
        return self

    def predict(self, z: np.ndarray) -> np.ndarray:
        return np.full(z.shape[0], self.c)


def two_states(seed: int = 0) -> Transitions:
    """Terminal one-step transitions at the states 0 and 0.5, 4 actions each (seeded rewards)."""
    rng = np.random.default_rng(seed)
    s = np.repeat([0.0, 0.5], 4)[:, None]
    a = np.tile(np.linspace(-1.0, 1.0, 4), 2)[:, None]
    r = rng.standard_normal(8) + np.repeat([0.0, 3.0], 4)
    return Transitions.flat(s, a, r, s, np.ones(8, bool))


def brute_weights(s: np.ndarray, adv: np.ndarray, tau: float, center: str) -> np.ndarray:
    """u_i = exp(tau (A_i - m_A(s_i)) / sigma_A(s_i)), eqs. (4.13), (4.14), over all data."""
    w = np.exp(-D * (s[:, None] - s[None, :]) ** 2)
    m = w @ adv / w.sum(axis=1)
    if center == "own":
        sd = np.sqrt(w @ (adv - m) ** 2 / w.sum(axis=1))
    else:
        sd = np.sqrt(w @ adv**2 / w.sum(axis=1) - m**2)
    return np.exp(tau * (adv - m) / sd)


def per_state_mean(s: np.ndarray, y: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The tabular weighted regression of V: sum u y / sum u per distinct state, at each row."""
    return np.array([np.sum((u * y)[s == si]) / np.sum(u[s == si]) for si in s])


@pytest.mark.parametrize("center", ["own", "query"])
@pytest.mark.parametrize("compiled", [False, True])
def test_two_iterations_of_algorithm_1_by_hand(center: str, compiled: bool) -> None:
    """A(i) = Q_2(i) - V_1(s_i) with V_1 differing between overlapping states: the weights of
    the 2nd iteration and V_2 by hand (seed 0; both readings, numpy and compiled sums, 1e-12)."""
    data = two_states()
    s, r = data.states[:, 0], data.rewards
    tau = 1.5
    learner = AwrFqi(1, [-1.0], [1.0], [D], TabularRegressor(), TabularRegressor(), tau,
                     variance_center=center, compiled=compiled, iterations=2)
    learner.add(data)
    res = learner.fit()
    u1 = brute_weights(s, r, tau, center)  # V_0 = 0: A = Q_1 = r
    v1 = per_state_mean(s, r, u1)
    assert abs(v1[0] - v1[-1]) > 1.0
    u2 = brute_weights(s, r - v1, tau, center)
    np.testing.assert_allclose(learner.weights, u2, rtol=1e-12)
    np.testing.assert_allclose(res.next_values, per_state_mean(s, r, u2), rtol=1e-12)


@pytest.mark.parametrize("compiled", [False, True])
def test_the_statistics_use_the_k_nearest_states(compiled: bool) -> None:
    """neighbours = 3: m_A, sigma_A of eq. (4.14) over the 3 nearest data states (each state
    itself and two others; distinct random states, seed 6), weights by hand to 1e-12."""
    rng = np.random.default_rng(6)
    s = rng.uniform(-1.0, 1.0, 12)
    r = rng.standard_normal(12)
    data = Transitions.flat(s[:, None], rng.uniform(-1, 1, (12, 1)), r, s[:, None],
                            np.ones(12, bool))
    learner = AwrFqi(1, [-1.0], [1.0], [D], TabularRegressor(), TabularRegressor(), 1.0,
                     neighbours=3, compiled=compiled, iterations=1)
    learner.add(data)
    learner.fit()
    w = np.exp(-D * (s[:, None] - s[None, :]) ** 2)
    far = np.argsort(np.abs(s[:, None] - s[None, :]), axis=1)[:, 3:]
    np.put_along_axis(w, far, 0.0, axis=1)
    m = w @ r / w.sum(axis=1)
    sd = np.sqrt(w @ (r - m) ** 2 / w.sum(axis=1))
    np.testing.assert_allclose(learner.weights, np.exp((r - m) / sd), rtol=1e-12)


def test_fitted_values_reading_regresses_v_on_q() -> None:
    """value_targets="fitted": V on Q_{k+1}(s_i, a_i) (a Q fit predicting 5 everywhere, so
    all A equal and u = 1); "targets": V on the Bellman targets, their mean (round-off)."""
    s = np.zeros((4, 1))
    a = np.array([[0.0], [0.0], [1.0], [1.0]])
    r = np.array([1.0, 3.0, -1.0, 0.0])
    data = Transitions.flat(s, a, r, s, np.ones(4, bool))
    got = {}
    for reading in ("targets", "fitted"):
        learner = AwrFqi(1, [-1.0], [1.0], [D], Constant(5.0), TabularRegressor(), 1.0,
                         value_targets=reading, iterations=1)
        learner.add(data)
        got[reading] = learner.fit().next_values
        np.testing.assert_array_equal(learner.weights, np.ones(4))
    np.testing.assert_allclose(got["targets"], np.full(4, r.mean()), rtol=1e-14)
    np.testing.assert_allclose(got["fitted"], np.full(4, 5.0), rtol=1e-14)


def test_fit_result_and_bellman_targets() -> None:
    """FitResult: N, L, the last targets r + gamma V_{L-1}(s') (eq. (4.1)) and V_L(s'); the
    target's argument checks; gamma = 0 and 1 are valid (seed 0, round-off 1e-12)."""
    from ocskills.learn.value import bellman_targets
    from ocskills.learn.value.fqi import check_gamma

    s = np.array([[0.0], [0.5], [0.0]])
    data = Transitions.flat(s, np.zeros((3, 1)), np.array([1.0, -2.0, 0.5]), s[::-1])
    learner = AwrFqi(1, [-1.0], [1.0], [D], TabularRegressor(), TabularRegressor(), 0.0,
                     gamma=0.5, iterations=3)
    learner.add(data)
    res = learner.fit()
    assert (res.n_samples, res.iterations) == (3, 3)
    v = np.zeros(3)
    for _ in range(3):  # tau = 0: V is the mean target per state
        targets = data.rewards + 0.5 * v
        v = per_state_mean(s[:, 0], targets, np.ones(3))[::-1]
    np.testing.assert_allclose(res.targets, targets, rtol=1e-12)
    np.testing.assert_allclose(res.next_values, v, rtol=1e-12)
    with pytest.raises(ShapeError, match=r"^next_values must have shape \(3,\), got shape "
                                         r"\(2,\)$"):
        bellman_targets(data, np.zeros(2), 0.5)
    assert check_gamma(1.0) == 1.0 and check_gamma(0.0) == 0.0
    with pytest.raises(ConfigError, match=r"^discount factor gamma must lie in \[0, 1\], "
                                          r"got 1\.5$"):
        check_gamma(1.5)


@pytest.mark.parametrize("compiled", [False, True])
def test_the_bound_is_the_local_maximum_of_the_targets(compiled: bool) -> None:
    """V that predicts 100 everywhere is cut to max_{w_i(s') > 0.001} Q~(i) (ch. 4.4.1) at
    every s'_i (kernel D = 20: radius 0.59), value_bound's local maximum (seed 1)."""
    rng = np.random.default_rng(1)
    s = rng.uniform(-2.0, 2.0, (20, 1))
    r = rng.standard_normal(20)
    s2 = np.clip(s + 0.3, -2.0, 2.0)
    data = Transitions.flat(s, rng.uniform(-1, 1, (20, 1)), r, s2, np.ones(20, bool))
    index = state_index(s, metric_bandwidth([20.0]))
    for k in (None, 2):  # all samples above the threshold, or the 2 nearest of them
        learner = AwrFqi(1, [-1.0], [1.0], [20.0], TabularRegressor(), Constant(100.0),
                         bound_value=True, compiled=compiled, iterations=1, neighbours=k)
        learner.add(data)
        got = learner.fit().next_values
        ref = value_bound(index, s2, r, 1e-3, neighbours=50 if k is None else k)
        np.testing.assert_allclose(got, ref, rtol=0, atol=0)
        assert np.all(got < 100.0) and len(np.unique(got)) > 2
    assert np.any(ref < value_bound(index, s2, r, 1e-3, neighbours=50))


def test_awr_argument_messages_in_full() -> None:
    args = (1, [-1.0], [1.0], [D], TabularRegressor(), TabularRegressor())
    learner = AwrFqi(*args)
    wide = Transitions.flat(np.zeros((2, 1)), np.zeros((2, 2)), np.zeros(2), np.zeros((2, 1)))
    with pytest.raises(ShapeError, match=r"^actions must have shape \(any, 1\), got shape "
                                         r"\(2, 2\)$"):
        learner.start(wide)
    with pytest.raises(ConfigError, match=r"^AwrFqi\.iterate needs start\(data\) first "
                                          r"\(FittedQIteration\.fit\)$"):
        learner.iterate(two_states(), np.zeros(8))
    learner.start(two_states())
    three = Transitions.flat(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros(3), np.zeros((3, 1)))
    with pytest.raises(ConfigError, match=r"^AwrFqi\.iterate needs start\(data\) first"):
        learner.iterate(three, np.zeros(3))  # started on other data
    with pytest.raises(ConfigError, match=r"^alpha0 must be >= 0, got -1\.0$"):
        AwrFqi(*args, alpha0=-1.0)
    with pytest.raises(ConfigError, match=r"^sigma_init must be finite and >= 0, got \[-0\.5\]$"):
        AwrFqi(*args, sigma_init=[-0.5])
    with pytest.raises(ConfigError, match=r"^threads must be a positive integer, got 1\.5$"):
        AwrFqi(*args, threads=1.5)  # type: ignore[arg-type]


def test_greedy_policy_is_the_clipped_mean() -> None:
    """explore=False: a = clip(mu(s), lower, upper); mu extrapolates a = 2 s beyond the box."""
    s = np.linspace(-0.5, 0.5, 11)[:, None]
    data = Transitions.flat(s, 2.0 * s, np.zeros(11), s, np.ones(11, bool))
    learner = AwrFqi(1, [-0.4], [0.6], [D], TabularRegressor(), TabularRegressor(), 0.0,
                     iterations=1, seed=0)
    learner.add(data)
    learner.fit()
    policy = learner.greedy_policy(lambda x: x)
    mu = learner.policy_model.mean(np.array([[-3.0], [0.1], [3.0]]))[:, 0]
    assert mu[0] < -0.4 and mu[2] > 0.6
    acts = [policy.act(np.array([x]), 0)[0] for x in (-3.0, 0.1, 3.0)]
    np.testing.assert_allclose(acts, [-0.4, mu[1], 0.6], rtol=0, atol=1e-15)


def test_metric_diagonal_is_the_metric() -> None:
    """1 / (2 h^2) undoes h = 1 / sqrt(2 D): the diagonal itself (round-off 1e-14)."""
    np.testing.assert_allclose(metric_diagonal("D", [30.0, 3.0], 2), [30.0, 3.0], rtol=1e-14)
    np.testing.assert_allclose(metric_diagonal("D", np.diag([0.5, 7.0]), 2), [0.5, 7.0],
                               rtol=1e-14)
    lawer = Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0])
    np.testing.assert_allclose(lawer.q_metric, [30.0, 3.0, 2.0], rtol=1e-14)


def test_lawer_defaults_and_messages() -> None:
    """tau = 1, forget radius 0.5, compiled kernels, the bound on; the options reach AwrFqi."""
    lawer = Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0])
    assert (lawer.tau, lawer.forget_radius, lawer.forget_max_newer) == (1.0, 0.5, None)
    assert lawer.compiled is True and lawer.bound_value is True and lawer.neighbours is None
    seven = Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0], neighbours=7, compiled=False,
                  forget_max_newer=3, forget_radius=0.25)
    assert (seven.neighbours, seven.compiled, seven.forget_max_newer) == (7, False, 3)
    assert seven.forget_radius == 0.25 and seven.policy_model.neighbours == 7
    with pytest.raises(ShapeError, match=r"^D must have shape \(2,\), got shape \(3,\)$"):
        Lawer(2, [-1.0], [1.0], D=[30.0, 3.0, 1.0], D_A=[2.0])
    with pytest.raises(ShapeError, match=r"^D_A must have shape \(1,\), got shape \(2,\)$"):
        Lawer(2, [-1.0], [1.0], D=[30.0, 3.0], D_A=[2.0, 2.0])
    with pytest.raises(BoundsError, match=r"^action: lower bound 1 > upper bound -1 at index 0"):
        Lawer(2, [1.0], [-1.0], D=[30.0, 3.0], D_A=[2.0])
    fresh = Lawer(1, [-1.0], [1.0], D=[30.0], D_A=[2.0])
    with pytest.raises(ConfigError, match=r"^Lawer\.fit_q needs start\(data\) first "
                                          r"\(FittedQIteration\.fit\)$"):
        fresh.fit_q(two_states(), np.zeros(8))
    with pytest.raises(ConfigError, match=r"^Lawer\.fit_v needs start\(data\) first "
                                          r"\(FittedQIteration\.fit\)$"):
        fresh.fit_v(two_states(), np.zeros(8), np.ones(8))


def test_learn_passes_the_episode_length_and_records_each_cycle() -> None:
    """n_steps reaches collection and evaluation; cycle index, actions and phase times
    (seed 0; the phases add up to the cycle's wall time to round-off)."""
    from value_lq_task import LqTask

    task = LqTask()
    lawer = Lawer(1, [-2.0], [2.0], D=[20.0], D_A=[2.0], iterations=2, seed=0, compiled=False)
    records = lawer.learn(task, cycles=2, n_fixed=1, n_random=1, n_steps=5)
    assert [r.cycle for r in records] == [0, 1]
    assert [r.n_samples for r in records] == [10, 20]  # 2 episodes of 5 steps per cycle
    for r in records:
        assert r.greedy_actions.shape == (5, 1)
        assert min(r.collect_s, r.fit_s, r.evaluate_s) > 0
        assert r.collect_s + r.fit_s + r.evaluate_s == pytest.approx(r.wall_time_s, abs=1e-9)
    with pytest.raises(ConfigError, match=r"^learn needs cycles >= 1, got 0$"):
        lawer.learn(task, cycles=0, n_fixed=1, n_random=0)


def test_evaluate_starts_from_a_seeded_generator() -> None:
    """The greedy run uses its own generator seeded 0: with random starts the same return
    twice, the one of a rollout from rng(0); the backend argument reaches the rollout."""
    from value_lq_task import LqTask

    from ocskills.core.seeding import make_rng
    from ocskills.learn.value.collect import episode_transitions

    task = LqTask(random_start=True)
    lawer = Lawer(1, [-2.0], [2.0], D=[20.0], D_A=[2.0], iterations=2, seed=0, compiled=False)
    lawer.learn(task, cycles=1, n_fixed=1, n_random=1, n_steps=5)
    ret, acts = lawer.evaluate(task, n_steps=5)
    again, _ = lawer.evaluate(task, n_steps=5)
    data, ref = episode_transitions(task, lawer.greedy_policy(lambda x: x), make_rng(0),
                                    lambda x: x, 5)
    assert ret == again == ref
    np.testing.assert_array_equal(acts, data.actions)
    with pytest.raises(ConfigError, match=r"^task 'lq-1d' does not support backend 'mujoco'; "
                                          r"valid backends: symbolic$"):
        lawer.evaluate(task, n_steps=5, backend="mujoco")  # no MuJoCo twin of this task


def test_local_forgetting_is_keep_mask_on_the_scaled_pairs() -> None:
    """forget() keeps keep_mask([s, a] / h) of the pairs scaled by diag(D, D_A)'s bandwidths
    (h = 0.16 and 0.5; seed 4); an empty history is left alone; bad settings are refused."""
    from ocskills.learn.value.forgetting import keep_mask

    rng = np.random.default_rng(4)
    s, a = rng.uniform(-0.3, 0.3, (40, 1)), rng.uniform(-1.0, 1.0, (40, 1))
    lawer = Lawer(1, [-1.0], [1.0], D=[20.0], D_A=[2.0], forget_max_newer=2, forget_radius=0.5)
    lawer.forget()  # nothing to forget yet
    assert len(lawer.history) == 0
    lawer.add(Transitions.flat(s, a, np.zeros(40), s))
    lawer.forget()
    h = metric_bandwidth([20.0, 2.0])
    keep = keep_mask(np.hstack([s, a]) / h, 2, 0.5)
    assert 5 < keep.sum() < 35  # the radius thins some but not all pairs
    np.testing.assert_array_equal(lawer.history.data.states, s[keep])
    np.testing.assert_array_equal(lawer.history.data.actions, a[keep])
    with pytest.raises(ConfigError, match=r"^forgetting needs max_newer >= 1 and radius > 0, "
                                          r"got 0, 0\.5$"):
        Lawer(1, [-1.0], [1.0], D=[20.0], D_A=[2.0], forget_max_newer=0)
    with pytest.raises(ConfigError, match=r"^forgetting needs max_newer >= 1 and radius > 0, "
                                          r"got 2, -1\.0$"):
        Lawer(1, [-1.0], [1.0], D=[20.0], D_A=[2.0], forget_max_newer=2, forget_radius=-1.0)


@pytest.mark.parametrize("compiled", [False, True])
def test_lawer_is_awr_fqi_with_lwr_regressions(compiled: bool) -> None:
    """LAWER's cached smoother and weighted refits (eqs. (4.15), (4.16)) against the generic
    AWR-FQI with LWR regressors of the same metrics and k = 6 (seed 5; 3 iterations, the bound
    on): V at s'_i, the weights and the fitted Q and V functions agree to round-off (1e-9)."""
    from ocskills.learn.regression import LwrRegression

    rng = np.random.default_rng(5)
    s = rng.uniform(-1.0, 1.0, (60, 1))
    a = rng.uniform(-1.0, 1.0, (60, 1))
    r = -(s[:, 0] ** 2) - (a[:, 0] - 0.5 * s[:, 0]) ** 2
    s2 = np.clip(s + 0.2 * a, -1.0, 1.0)
    data = Transitions.flat(s, a, r, s2)
    lawer = Lawer(1, [-1.0], [1.0], D=[3.0], D_A=[2.0], tau=2.0, neighbours=6, gamma=0.9,
                  iterations=3, compiled=compiled)
    awr = AwrFqi(1, [-1.0], [1.0], [3.0], LwrRegression([3.0, 2.0], 6), LwrRegression([3.0], 6),
                 2.0, bound_value=True, neighbours=6, gamma=0.9, iterations=3)
    results = []
    for learner in (lawer, awr):
        learner.add(data)
        results.append(learner.fit())
    np.testing.assert_allclose(results[0].next_values, results[1].next_values, rtol=1e-9)
    np.testing.assert_allclose(lawer.weights, awr.weights, rtol=1e-9)
    assert np.ptp(lawer.weights) > 1.0  # tau = 2: the weights differ between the samples
    sa = rng.uniform(-1.0, 1.0, (7, 2))
    np.testing.assert_allclose(lawer.q.predict(sa), awr.q.predict(sa), rtol=1e-9)
    np.testing.assert_allclose(lawer.v.predict(sa[:, :1]), awr.v.predict(sa[:, :1]), rtol=1e-9)


def test_awr_defaults_and_name_messages() -> None:
    """tau = 1, no bound, alpha0 = 3 (the thesis' weight of sigma_init^2), numpy sums on one
    thread, L = 50; k reaches the policy fit; unknown readings named in full."""
    args = (1, [-1.0], [1.0], [D], TabularRegressor(), TabularRegressor())
    awr = AwrFqi(*args)
    assert (awr.tau, awr.bound_value, awr.alpha0, awr.compiled, awr.threads) == (
        1.0, False, 3.0, False, 1)
    assert awr.iterations == 50 and awr.gamma == 0.99
    assert (awr.value_targets, awr.variance_center) == ("targets", "own")
    k3 = AwrFqi(*args, neighbours=3, iterations=1)
    k3.add(two_states())
    k3.fit()
    assert k3.policy_model.neighbours == 3
    with pytest.raises(UnknownNameError, match=r"^unknown value target 'best'; valid value "
                                               r"target names: fitted, targets$"):
        AwrFqi(*args, value_targets="best")
    with pytest.raises(UnknownNameError, match=r"^unknown variance center 'median'; valid "
                                               r"variance center names: own, query$"):
        AwrFqi(*args, variance_center="median")
