"""Contextual interface and RWR: weighted ML, a linear-Gaussian toy with a known optimum, cannon."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    NonFiniteCostError,
    ShapeError,
    SolverError,
)
from ocskills.learn.policy_search import (
    CMAES,
    RWR,
    BoxSpace,
    ContextualIterationInfo,
    ContextualPolicySearch,
    LinearGaussianPolicy,
    optimize,
    optimize_contextual,
)
from ocskills.learn.policy_search.contextual import (
    ContextualEvaluator,
    rwr_weights,
    weighted_linear_regression,
)
from ocskills.tasks import lq_toy, make_task

# linear-Gaussian toy: C(s, w) = |w - (M s + b)|^2, s ~ N(0, I); the optimal policy is w = M s + b
M = np.array([[0.5, -0.3], [0.2, 0.4]])
B = np.array([0.1, -0.2])
SPACE = BoxSpace.uniform(2, -5.0, 5.0)


def toy_cost(contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
    return np.sum((params - (contexts @ M.T + B)) ** 2, axis=1)


def toy_contexts(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.standard_normal((n, 2))


# -- pure functions --------------------------------------------------------------------------
def test_weighted_regression_is_weighted_least_squares() -> None:
    rng = np.random.default_rng(0)
    phi = np.hstack([np.ones((30, 1)), rng.normal(size=(30, 3))])
    w = rng.normal(size=(30, 2))
    d = rng.uniform(0.1, 1.0, 30)
    gain, cov = weighted_linear_regression(phi, w, d)
    # reference: least squares on sqrt(d)-scaled rows; weighted residual covariance (1e-10)
    ref = np.linalg.lstsq(np.sqrt(d)[:, None] * phi, np.sqrt(d)[:, None] * w, rcond=None)[0].T
    np.testing.assert_allclose(gain, ref, atol=1e-10)
    r = w - phi @ ref.T
    np.testing.assert_allclose(cov, (d[:, None] * r).T @ r / d.sum(), atol=1e-10)
    # noise-free linear data is recovered exactly, with zero covariance (round-off, 1e-10)
    a_true = rng.normal(size=(2, 4))
    gain, cov = weighted_linear_regression(phi, phi @ a_true.T, d)
    np.testing.assert_allclose(gain, a_true, atol=1e-10)
    np.testing.assert_allclose(cov, 0.0, atol=1e-10)
    with pytest.raises(ConfigError, match="weights"):
        weighted_linear_regression(phi, w, np.zeros(30))
    with pytest.raises(ConfigError, match="ridge"):
        weighted_linear_regression(phi, w, d, ridge=-1.0)


def test_rwr_weights_are_normalized_exponentiated_costs() -> None:
    d = rwr_weights([3.0, 1.0, 2.0], beta=4.0)
    np.testing.assert_allclose(d.sum(), 1.0, atol=1e-15)
    # best / worst ratio exp(beta) after min-max normalization (1e-12 relative)
    np.testing.assert_allclose(d[1] / d[0], np.exp(4.0), rtol=1e-12)
    np.testing.assert_allclose(rwr_weights([5.0, 5.0], 4.0), [0.5, 0.5], atol=1e-15)


def test_linear_gaussian_policy_moments_and_density() -> None:
    cov = np.array([[0.04, 0.01], [0.01, 0.09]])
    pol = LinearGaussianPolicy(np.hstack([B[:, None], M]), cov)
    s = np.array([[1.0, 2.0], [0.0, -1.0]])
    np.testing.assert_allclose(pol.mean(s), s @ M.T + B, atol=1e-15)
    rng = np.random.default_rng(1)
    x = pol.sample(np.repeat(s[:1], 20000, axis=0), rng)
    # sample moments of 20000 draws: mean within 5 standard errors, covariance within 5 %
    np.testing.assert_allclose(x.mean(axis=0), pol.mean(s[:1])[0], atol=5 * 0.3 / np.sqrt(2e4))
    np.testing.assert_allclose(np.cov(x.T), cov, rtol=0.05, atol=1e-4)
    ref = -0.5 * (np.log(np.linalg.det(2 * np.pi * cov))
                  + (x[0] - pol.mean(s[:1])[0]) @ np.linalg.solve(cov, x[0] - pol.mean(s[:1])[0]))
    np.testing.assert_allclose(pol.log_density(s[:1], x[:1]), [ref], atol=1e-12)
    with pytest.raises(BoundsError, match="semi-definite"):
        LinearGaussianPolicy(np.zeros((2, 3)), np.array([[1.0, 0.0], [0.0, -1.0]]))
    with pytest.raises(ShapeError,
                       match=r"covariance must have shape \(2, 2\), got shape \(3, 3\)"):
        LinearGaussianPolicy(np.zeros((2, 3)), np.eye(3))
    with pytest.raises(ShapeError,
                       match=r"contexts must have shape \(any, 2\), got shape \(2, 3\)"):
        pol.mean(np.zeros((2, 3)))


# -- learning --------------------------------------------------------------------------------
def test_rwr_recovers_the_optimal_linear_policy() -> None:
    rwr = RWR(SPACE, 2, exploration_rate=0.1, popsize=40, beta=5.0, seed=0)
    res = optimize_contextual(rwr, toy_cost, toy_contexts, n_iterations=60, seed=10)
    pol = res.policy
    assert isinstance(pol, LinearGaussianPolicy)
    # M and b within 1e-6 (measured 6e-9 and 3e-9 over seeds 0-4; the initial error is 0.5)
    np.testing.assert_allclose(pol.context_gain, M, atol=1e-6)
    np.testing.assert_allclose(pol.offset, B, atol=1e-6)
    # the exploration contracts around the optimum (measured std ~2e-9)
    assert np.sqrt(np.diag(pol.covariance)).max() < 1e-6
    assert res.episodes == 2400 and res.iterations == 60 and res.stop_reason == "n_iterations"
    np.testing.assert_array_equal(res.curve.episodes, 40 * np.arange(1, 61))
    assert np.isnan(res.curve.test_cost).all()


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_rwr_without_a_floor_converges_prematurely_on_the_lq_toy(seed: int) -> None:
    # The thesis' RWR is the plain M-projection (VIP with L = 1, no rho, no baseline, Sec.
    # 10.4.4): no exploration floor, so min_exploration = 0 is the default. Its weighted ML
    # covariance collapses before the mean reaches the optimum of the LQ toy; the floor
    # (an option) keeps the search going.
    def cost(contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
        return lq_toy.expected_cost(params)

    def draw(rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(-1.0, 1.0, (n, 1))

    j0 = float(lq_toy.expected_cost(lq_toy.W0))
    final = {}
    for floor in (0.0, 0.005):
        rwr = RWR(lq_toy.SPACE, 1, lq_toy.W0, popsize=20, exploration_rate=0.05,
                  min_exploration=floor, seed=seed)
        assert RWR(lq_toy.SPACE, 1).min_exploration == 0.0
        optimize_contextual(rwr, cost, draw, n_episodes=1000, seed=seed + 1)
        pol = rwr.policy
        assert isinstance(pol, LinearGaussianPolicy)
        std = np.sqrt(np.diag(pol.covariance))
        final[floor] = (float(lq_toy.expected_cost(rwr.mean(np.zeros((1, 1)))[0])) / j0, std)
    # no floor: std below 1e-4 (measured 2e-9 ... 3e-5, seeds 0-5) and J(mean) above 5 % of
    # J(w0) (measured 6.7 % ... 59 %); floor 0.005: std >= the floor, J below 0.1 % (1e-4 ... 2e-4)
    assert final[0.0][1].max() < 1e-4 and final[0.0][0] > 0.05
    assert final[0.005][1].min() >= 0.005 and final[0.005][0] < 1e-3


def test_contextual_loop_improves_the_cannon() -> None:
    task = make_task("cannon")
    space = BoxSpace(*task.param_bounds)
    tests = task.sample_context(np.random.default_rng(100), 20)  # fixed test contexts
    rwr = RWR(space, 2, exploration_rate=0.2, popsize=50, beta=10.0, min_exploration=0.01,
              seed=0)
    c0 = float(np.mean(task.cost(tests, rwr.mean(tests))))
    seen: list[ContextualIterationInfo] = []
    res = optimize_contextual(rwr, task.cost, task.sample_context, n_iterations=40, seed=10,
                              test_contexts=tests, test_cost=task.cost, callback=seen.append)
    final = res.curve.test_cost[-1]
    # the mean test cost falls below 3 % of the initial policy's (measured 0.3-1.3 %, seeds 0-5)
    assert final < 0.03 * c0
    miss = np.sqrt(task.cost(tests, rwr.mean(tests)) / task.weight)
    assert miss.mean() < 0.5  # [m]; measured 0.16-0.39 over seeds 0-5 (thesis' M-proj.: 0.26)
    assert len(seen) == 40 and seen[-1].test_cost == final
    assert seen[0].contexts.shape == (50, 2) and np.all(space.contains(seen[0].params))
    assert res.curve.batch_mean[-1] < res.curve.batch_mean[0]
    assert set(res.curve.as_dict()) == {"episodes", "batch_mean", "test_cost"}


def test_rwr_state_round_trip_continues_identically() -> None:
    a = RWR(SPACE, 2, popsize=10, n_history=25, seed=3)
    rng = np.random.default_rng(0)
    for _ in range(3):
        s = toy_contexts(rng, 10)
        w = a.ask(s)
        a.tell(s, w, toy_cost(s, w))
    assert a.history.costs.shape == (25,)  # the last 25 samples of 30
    state = pickle.loads(pickle.dumps(a.state_dict()))
    b = RWR(SPACE, 2, popsize=10, n_history=25, seed=99)
    b.load_state_dict(state)
    s = toy_contexts(rng, 10)
    wa, wb = a.ask(s), b.ask(s)
    np.testing.assert_array_equal(wa, wb)
    a.tell(s, wa, toy_cost(s, wa))
    b.tell(s, wb, toy_cost(s, wb))
    np.testing.assert_array_equal(a.policy.mean(s), b.policy.mean(s))
    assert a.iteration == b.iteration == 4 and b.n_candidates == 40


# -- interface errors ------------------------------------------------------------------------
def test_contextual_interface_rejects_bad_input() -> None:
    rwr = RWR(SPACE, 2, popsize=5, seed=0)
    s = np.zeros((5, 2))
    w = rwr.ask(s)
    with pytest.raises(ShapeError, match="contexts"):
        rwr.ask(np.zeros((5, 3)))  # contexts of the wrong dimension
    with pytest.raises(ShapeError, match="contexts"):
        rwr.ask(np.zeros((0, 2)))
    with pytest.raises(ShapeError, match="params"):
        rwr.tell(s, w[:4], np.ones(4))
    costs = np.ones(5)
    costs[3] = np.inf
    with pytest.raises(NonFiniteCostError, match=r"costs\[3\] = inf"):
        rwr.tell(s, w, costs)
    assert rwr.iteration == 0
    with pytest.raises(ConfigError, match="popsize"):
        RWR(SPACE, 2, popsize=3)
    with pytest.raises(ConfigError, match="context_dim"):
        RWR(SPACE, 0)
    with pytest.raises(ConfigError, match="beta"):
        RWR(SPACE, 2, beta=0.0)
    with pytest.raises(ConfigError, match="n_history"):
        RWR(SPACE, 2, n_history=0)


def test_contextual_loop_checks_its_arguments() -> None:
    rwr = RWR(SPACE, 2, popsize=5, seed=0)
    with pytest.raises(ConfigError, match="together"):
        optimize_contextual(rwr, toy_cost, toy_contexts, n_iterations=1,
                            test_contexts=np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="positive integer"):
        optimize_contextual(rwr, toy_cost, toy_contexts, n_episodes=0)
    with pytest.raises(ConfigError, match="optimize_contextual"):
        optimize(rwr, lambda p: np.zeros(len(p)), n_iterations=1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="ContextualPolicySearch"):
        optimize_contextual(CMAES(SPACE), toy_cost, toy_contexts,  # type: ignore[arg-type]
                            n_iterations=1)
    with pytest.raises(ShapeError, match="contextual costs"):
        optimize_contextual(rwr, lambda s, w: np.zeros(1), toy_contexts, n_iterations=1)
    assert rwr.iteration == 0


class _Outside(ContextualPolicySearch):
    """A broken learner that proposes parameters outside the box."""

    popsize = 3

    def _ask(self, contexts: np.ndarray) -> np.ndarray:
        return np.full((contexts.shape[0], self.dim), 10.0)

    def _tell(self, contexts: np.ndarray, params: np.ndarray, costs: np.ndarray) -> None:
        pass

    def _policy(self) -> LinearGaussianPolicy:
        return LinearGaussianPolicy(np.zeros((self.dim, 1 + self.context_dim)), np.eye(self.dim))

    def _get_state(self) -> dict:
        return {}

    def _set_state(self, state: dict) -> None:
        pass


def test_base_rejects_proposals_outside_the_box_and_counts_episodes() -> None:
    with pytest.raises(SolverError, match="outside the bounds"):
        _Outside(SPACE, 2).ask(np.zeros((3, 2)))

    class Counted:
        episodes = 0

        def context_costs(self, contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
            self.episodes += 3 * len(params)  # e.g. three roll-outs per pair
            return toy_cost(contexts, params)

    ev = Counted()
    assert isinstance(ev, ContextualEvaluator)
    res = optimize_contextual(RWR(SPACE, 2, popsize=5, seed=0), ev, toy_contexts,
                              n_episodes=40, seed=0)
    assert res.episodes == 45 and res.iterations == 3 and res.stop_reason == "n_episodes"
