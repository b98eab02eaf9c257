"""PI2: equations against a loop reference, improvement on a basis-function toy, bounds, state."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    AveragedEvaluator,
    BoxSpace,
    RolloutEvaluator,
    StepOutcome,
    StepRollout,
    optimize,
    pi2_delta,
    pi2_probabilities,
    project_noise,
)

T, N_BASIS = 40, 6


def basis() -> np.ndarray:
    """Normalized Gaussian activations g_t, shape (T, N_BASIS) (like a DMP's features)."""
    t = np.linspace(0.0, 1.0, T)
    c = np.linspace(0.0, 1.0, N_BASIS)
    g = np.exp(-0.5 * ((t[:, None] - c[None, :]) / 0.1) ** 2)
    return g / g.sum(axis=1, keepdims=True)


G = basis()
THETA_STAR = np.array([0.6, -0.4, 0.7, 0.2, -0.7, 0.5])
SPACE = BoxSpace.uniform(N_BASIS, -1.0, 1.0)


def toy_rollout(step_params: np.ndarray, rng: np.random.Generator) -> StepOutcome:
    """a_t = g_t^T theta_t; q_t = (a_t - g_t^T theta*)^2 (a per-step tracking cost)."""
    a = np.sum(G * step_params, axis=1)
    return StepOutcome((a - G @ THETA_STAR) ** 2, 0.0, G)


def noise_free_cost(params: np.ndarray) -> np.ndarray:
    return np.array([np.sum((G @ (p - THETA_STAR)) ** 2) for p in np.atleast_2d(params)])


# -- equations -------------------------------------------------------------------------------
def reference_delta(theta: FloatArray, eps: FloatArray, q: FloatArray, phi: FloatArray,
                    g: FloatArray, h: float, r: float) -> FloatArray:
    """Theodorou et al. (2010) Table 2, written with explicit loops (R = r I, one block)."""
    n_k, n_t, dim = eps.shape
    me = np.zeros_like(eps)
    for k in range(n_k):
        for t in range(n_t):
            gt = g[k, t]
            m = np.outer(gt, gt) / (gt @ gt)  # R^-1 g g^T / (g^T R^-1 g)
            me[k, t] = m @ eps[k, t]
    S = np.zeros((n_k, n_t))
    for k in range(n_k):
        for i in range(n_t):
            S[k, i] = phi[k] + q[k, i:].sum()
            for j in range(i + 1, n_t):
                v = theta + me[k, j]
                S[k, i] += 0.5 * r * v @ v
    P = np.zeros_like(S)
    for i in range(n_t):
        s = (S[:, i] - S[:, i].min()) / (S[:, i].max() - S[:, i].min())
        P[:, i] = np.exp(-h * s) / np.exp(-h * s).sum()
    d_t = np.array([sum(P[k, i] * me[k, i] for k in range(n_k)) for i in range(n_t)])
    w = np.abs(g).mean(axis=0)
    delta = np.zeros(dim)
    for j in range(dim):
        num = sum((n_t - i) * w[i, j] * d_t[i, j] for i in range(n_t))
        den = sum((n_t - i) * w[i, j] for i in range(n_t))
        delta[j] = num / den
    return delta


def test_pi2_delta_matches_loop_reference() -> None:
    rng = np.random.default_rng(0)
    n_k, n_t, dim = 5, 7, 4
    theta = rng.normal(size=dim)
    eps = rng.normal(size=(n_k, n_t, dim))
    q = rng.uniform(size=(n_k, n_t))
    phi = rng.uniform(size=n_k)
    g = rng.uniform(0.1, 1.0, size=(n_k, n_t, dim))
    for r in (0.0, 0.3):
        got = pi2_delta(theta, eps, q, phi, g, h=7.0, control_cost=r)
        # vectorised and loop versions agree to 1e-12
        np.testing.assert_allclose(got, reference_delta(theta, eps, q, phi, g, 7.0, r),
                                   rtol=0, atol=1e-12)


def test_probabilities_min_max_normalized() -> None:
    S = np.array([[1.0, 5.0, 2.0], [3.0, 5.0, 2.5], [2.0, 5.0, 10.0]])
    P = pi2_probabilities(S, h=10.0)
    np.testing.assert_allclose(P.sum(axis=0), 1.0, atol=1e-15)
    np.testing.assert_allclose(P[:, 1], 1 / 3, atol=1e-15)  # equal costs -> uniform
    # best / worst probability ratio is exp(h) after min-max normalization (1e-12 relative)
    np.testing.assert_allclose(P[0, 0] / P[1, 0], np.exp(10.0), rtol=1e-12)
    # invariant to affine transformations of the costs
    np.testing.assert_allclose(pi2_probabilities(3.0 * S + 100.0), P, atol=1e-15)


def test_projection_is_onto_the_basis() -> None:
    rng = np.random.default_rng(1)
    g = rng.uniform(size=(2, 3, 4))
    eps = rng.normal(size=(2, 3, 4))
    me = project_noise(eps, g)
    # M eps is parallel to g, and M is idempotent (1e-12)
    np.testing.assert_allclose(np.cross(me[..., :3], g[..., :3]), 0.0, atol=1e-12)
    np.testing.assert_allclose(project_noise(me, g), me, atol=1e-12)
    # g^T (eps - M eps) = 0: the removed part had no effect on a_t = g^T theta
    np.testing.assert_allclose(np.sum(g * (eps - me), axis=-1), 0.0, atol=1e-12)
    np.testing.assert_array_equal(project_noise(eps, None), eps)
    np.testing.assert_array_equal(project_noise(eps, np.zeros_like(g)), 0.0)
    # blocks: parameters 0-1 and 2 projected separately, parameter 3 in no block keeps M = I
    mb = project_noise(eps, g, [np.array([0, 1]), np.array([2])])
    np.testing.assert_allclose(mb[..., :2], project_noise(eps[..., :2], g[..., :2]), atol=1e-12)
    np.testing.assert_allclose(mb[..., 2:], eps[..., 2:], atol=1e-12)


def test_temporal_weighting_by_steps_to_go() -> None:
    # one parameter, two roll-outs; the better one at every step is roll-out 0
    eps = np.array([[[1.0], [3.0]], [[0.0], [0.0]]])
    q = np.array([[0.0, 0.0], [1.0, 1.0]])
    p0 = 1.0 / (1.0 + np.exp(-10.0))
    # delta = (2 * p0 * 1 + 1 * p0 * 3) / (2 + 1), weights T - t = 2, 1 (1e-14)
    np.testing.assert_allclose(pi2_delta(np.zeros(1), eps, q, np.zeros(2)),
                               [(2 * p0 + 3 * p0) / 3], atol=1e-14)


# -- learning --------------------------------------------------------------------------------
@pytest.mark.parametrize("noise", ["step", "episode"])
def test_pi2_reduces_cost_by_90_percent(noise: str) -> None:
    pi2 = PI2(SPACE, T, mean=np.zeros(N_BASIS), exploration_rate=0.1, popsize=10,
              decay=0.98, noise=noise, n_reuse=3, seed=2)
    c0 = noise_free_cost(pi2.mean)[0]
    res = optimize(pi2, RolloutEvaluator(toy_rollout, seed=3), n_iterations=60,
                   mean_evaluate=noise_free_cost)
    # > 90 % reduction of the noise-free cost of the mean (measured ~99.9 %)
    assert res.curve.mean_cost[-1] < 0.1 * c0
    assert res.episodes == 600  # 10 new roll-outs per update; re-used ones are not re-run
    np.testing.assert_allclose(res.mean, THETA_STAR, atol=0.1)  # measured 0.02


def test_episode_based_pi2_reduces_quadratic() -> None:
    pi2 = PI2(SPACE, 1, exploration_rate=0.1, decay=0.97, seed=4)
    ev = AveragedEvaluator(batch_cost=lambda p, r, k: noise_free_cost(p)[:, None], space=SPACE)
    c0 = noise_free_cost(pi2.mean)[0]
    res = optimize(pi2, ev, n_iterations=80, mean_evaluate=noise_free_cost)
    assert res.curve.mean_cost[-1] < 0.1 * c0  # > 90 % (measured ~99.99 %)


def test_step_parameters_stay_inside_bounds() -> None:
    pi2 = PI2(SPACE, T, mean=SPACE.upper, exploration_rate=0.7, seed=0)
    for _ in range(5):
        params, noise = pi2.ask_steps()
        assert params.shape == (10, N_BASIS) and noise.shape == (10, T, N_BASIS)
        executed = params[:, None, :] + noise
        assert np.all(executed >= SPACE.lower) and np.all(executed <= SPACE.upper)
        rollouts = RolloutEvaluator(toy_rollout, seed=1)(params, noise)
        pi2.tell_rollouts(params, rollouts)


def test_exploration_decay() -> None:
    pi2 = PI2(SPACE, T, exploration_rate=0.2, decay=0.5, min_exploration=0.03, seed=0)
    ev = RolloutEvaluator(toy_rollout, seed=0)
    sig = []
    for _ in range(4):
        p, n = pi2.ask_steps()
        pi2.tell_rollouts(p, ev(p, n))
        sig.append(pi2.exploration[0])
    np.testing.assert_allclose(sig, [0.1, 0.05, 0.03, 0.03], atol=1e-15)


def test_state_dict_round_trip_continues_identically() -> None:
    a = PI2(SPACE, T, exploration_rate=0.1, n_reuse=2, seed=8)
    ev = RolloutEvaluator(toy_rollout, seed=0)
    for _ in range(3):
        p, n = a.ask_steps()
        a.tell_rollouts(p, ev(p, n))
    state = pickle.loads(pickle.dumps(a.state_dict()))
    b = PI2(SPACE, T, exploration_rate=0.1, n_reuse=2, seed=123)
    b.load_state_dict(state)
    for _ in range(3):
        pa, na = a.ask_steps()
        pb, nb = b.ask_steps()
        np.testing.assert_array_equal(na, nb)
        recs = ev(pa, na)
        a.tell_rollouts(pa, recs)
        b.tell_rollouts(pb, recs)
    np.testing.assert_array_equal(a.mean, b.mean)
    with pytest.raises(ConfigError, match="cannot be loaded"):
        CMAES(SPACE).load_state_dict(state)


def test_bad_rollouts_give_clear_errors() -> None:
    pi2 = PI2(SPACE, 3, popsize=2, seed=0)
    p, n = pi2.ask_steps()
    with pytest.raises(ShapeError, match=r"rollouts must have shape \(2,\), got shape \(1,\)"):
        pi2.tell_rollouts(p, [StepRollout(np.ones(3), n[0])])
    with pytest.raises(ConfigError, match="basis"):
        pi2.tell_rollouts(p, [StepRollout(np.ones(3), n[0], basis=np.ones((3, N_BASIS))),
                              StepRollout(np.ones(3), n[1])])
    with pytest.raises(NonFiniteError,
                       match=r"step_costs must be finite \(no NaN or inf\), found non-finite"):
        StepRollout(np.array([1.0, np.nan, 0.0]), n[0])
    with pytest.raises(ShapeError, match=r"noise must have shape \(3, any\), got shape \(4, 6\)"):
        StepRollout(np.ones(3), np.ones((4, N_BASIS)))
    with pytest.raises(ConfigError, match="episode-wise"):
        optimize(CMAES(SPACE), RolloutEvaluator(toy_rollout), n_iterations=1)
    with pytest.raises(ConfigError, match=r"a parameter may belong to one block only"):
        PI2(SPACE, 3, blocks=[[0, 1], [1, 2]])
    with pytest.raises(ConfigError, match=r"noise must be"):
        PI2(SPACE, 3, noise="sometimes")


def test_noise_never_pushes_parameters_outside_by_rounding() -> None:
    rng = np.random.default_rng(5)
    space = BoxSpace(rng.uniform(-3, 0, 4), rng.uniform(0.1, 7, 4))
    for seed in range(30):
        mean = space.from_unit(rng.choice([0.0, 1.0, 0.3, 1e-9, 1 - 1e-12], size=4))
        pi2 = PI2(space, 5, mean=mean, exploration_rate=2.0, popsize=4, seed=seed)
        params, noise = pi2.ask_steps()  # raises SolverError if a step leaves the box
        assert np.all(space.contains(params[:, None, :] + noise))


def test_pi2_without_basis_uses_identity_projection() -> None:
    def rollout_without_basis(step_params: np.ndarray, rng: np.random.Generator) -> StepOutcome:
        return StepOutcome(toy_rollout(step_params, rng).step_costs)  # basis None -> M = I

    pi2 = PI2(SPACE, T, mean=np.zeros(N_BASIS), exploration_rate=0.1, decay=0.98,
              noise="episode", seed=1)
    c0 = noise_free_cost(pi2.mean)[0]
    res = optimize(pi2, RolloutEvaluator(rollout_without_basis, seed=2), n_iterations=60,
                   mean_evaluate=noise_free_cost)
    assert res.curve.mean_cost[-1] < 0.1 * c0  # > 90 % without the basis (measured 96-99.6 %)
