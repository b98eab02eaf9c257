"""Time-varying muscle synergies a(t) = sum_i c_i W_i(t - t_i) (ch. 5.2.4)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray, IntArray
from ocskills.movement.synergies.muscle import match_synergies
from ocskills.movement.synergies.time_varying import (
    cross_correlation,
    find_onsets,
    fit_coefficients,
    r_squared,
    time_varying_activation,
    update_waveforms,
)
from ocskills.movement.synergies.time_varying_fit import (
    fit_time_varying_synergies,
    polish_onsets,
    shift_synergy,
)


def _synergies(rng: np.random.Generator, K: int, D: int, L: int) -> np.ndarray:
    """Waveforms (K, D, L): one Gaussian burst per muscle, bursts spread over the whole window."""
    tau = np.arange(L)
    W = np.zeros((K, D, L))
    for i in range(K):
        centers = rng.permutation(np.linspace(0, L - 1, D))
        amps = rng.uniform(0.3, 1.0, D)
        W[i] = amps[:, None] * np.exp(-0.5 * ((tau[None] - centers[:, None]) / 2.0) ** 2)
    return W / np.sqrt(np.sum(W**2, axis=(1, 2)))[:, None, None]


def _episodes(seed: int, K: int = 3, D: int = 8, L: int = 15, N: int = 60,
              S: int = 20) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:
    rng = np.random.default_rng(seed)
    W = _synergies(rng, K, D, L)
    C = rng.uniform(0.5, 2.0, (S, K))
    onsets = rng.integers(0, N - L + 1, (S, K))
    return W, C, onsets, time_varying_activation(W, C, onsets, N)


def _naive(W: FloatArray, C: FloatArray, onsets: IntArray, N: int) -> FloatArray:
    K, D, L = W.shape
    X = np.zeros((C.shape[0], D, N))
    for s in range(C.shape[0]):
        for i in range(K):
            for tau in range(L):
                t = onsets[s, i] + tau
                if 0 <= t < N:
                    X[s, :, t] += C[s, i] * W[i, :, tau]
    return X


def test_synthesize_matches_the_definition_including_cut_synergies() -> None:
    rng = np.random.default_rng(0)
    W = rng.uniform(size=(3, 4, 6))
    C = rng.uniform(size=(5, 3))
    onsets = rng.integers(-5, 20, (5, 3))  # some synergies cut by the episode's start or end
    onsets[0] = [-5, 19, 0]
    X = time_varying_activation(W, C, onsets, 20)
    np.testing.assert_allclose(X, _naive(W, C, onsets, 20), atol=1e-14)
    one_episode = time_varying_activation(W, C[1], onsets[1], 20)
    np.testing.assert_allclose(one_episode, X[1], atol=0)


def test_cross_correlation_matches_the_definition() -> None:
    rng = np.random.default_rng(1)
    R = rng.normal(size=(2, 3, 12))
    W = rng.uniform(size=(2, 3, 4))
    phi = cross_correlation(R, W)
    assert phi.shape == (2, 2, 12 + 4 - 1)
    for s in range(2):
        for i in range(2):
            for j in range(phi.shape[2]):
                one = np.zeros((1, 2))
                one[0, i] = 1.0
                shifted = time_varying_activation(W, one, np.full((1, 2), j - 3), 12)[0]
                assert phi[s, i, j] == pytest.approx(np.sum(R[s] * shifted), abs=1e-10)


def test_steps_at_the_true_solution() -> None:
    W, C, onsets, X = _episodes(2)
    # the coefficients of the true onsets are the true ones (exact data; tolerance 1e-9)
    np.testing.assert_allclose(fit_coefficients(X, W, onsets), C, atol=1e-9)
    # the true synergies are a fixed point of the multiplicative update (tolerance 1e-9)
    np.testing.assert_allclose(update_waveforms(X, W, C, onsets), W, atol=1e-9)
    # matching pursuit with the true synergies finds the onsets to within one sample
    assert np.max(np.abs(find_onsets(X, W) - onsets)) <= 1


def test_multiplicative_update_keeps_non_negativity_and_does_not_increase_the_error() -> None:
    W, C, onsets, X = _episodes(3)
    Wk = np.random.default_rng(4).uniform(0.1, 1.0, W.shape)
    errors = []
    for _ in range(30):
        Wk = update_waveforms(X, Wk, C, onsets)
        assert np.all(Wk >= 0.0)
        errors.append(np.sum((X - time_varying_activation(Wk, C, onsets, X.shape[2])) ** 2))
    # Lee-Seung: non-increasing at fixed coefficients and onsets (up to rounding, 1e-12 rel.)
    assert np.all(np.diff(errors) <= 1e-12 * errors[0])
    assert errors[-1] < 0.5 * errors[0]


@pytest.mark.parametrize(("seed", "n_synergies"), [(5, 2), (6, 3)])
def test_fit_recovers_synergies_onsets_and_scalings(seed: int, n_synergies: int) -> None:
    W, C, onsets, X = _episodes(seed, K=n_synergies)
    L = W.shape[2]
    fit = fit_time_varying_synergies(X, n_synergies, L, seed=0, n_init=2)
    assert fit.r2 > 0.99  # exact data (brief: > 0.95)
    assert np.all(fit.W >= 0.0) and np.all(fit.coefficients >= 0.0)
    perm, similarity = match_synergies(W.reshape(n_synergies, -1).T,
                                       fit.W.reshape(n_synergies, -1).T)
    assert np.all(similarity > 0.99), similarity  # cosine similarity of the waveforms
    assert np.max(np.abs(fit.onsets[:, perm] - onsets)) <= 1  # [samples]
    # both unit-norm: the scalings agree to 5 %
    assert np.max(np.abs(fit.coefficients[:, perm] / C - 1.0)) < 0.05
    assert fit.reconstruction(X.shape[2]).shape == X.shape


def test_fit_on_noisy_data() -> None:
    W, C, onsets, X = _episodes(7)
    noisy = X + np.abs(np.random.default_rng(8).normal(0.0, 0.02, X.shape))
    fit = fit_time_varying_synergies(noisy, 3, W.shape[2], seed=1, n_init=2)
    assert fit.r2 > 0.95
    assert r_squared(X, fit.reconstruction(X.shape[2])) > 0.95  # close to the clean data too
    perm, similarity = match_synergies(W.reshape(3, -1).T, fit.W.reshape(3, -1).T)
    assert np.all(similarity > 0.98), similarity
    assert np.max(np.abs(fit.onsets[:, perm] - onsets)) <= 1  # [samples]


def test_polish_onsets_repairs_onsets_off_by_one_sample() -> None:
    W, C, onsets, X = _episodes(12)
    off = onsets + np.random.default_rng(13).integers(-1, 2, onsets.shape)
    assert np.any(off != onsets)
    np.testing.assert_array_equal(polish_onsets(X, W, off), onsets)
    # the previous onsets are kept where they fit better than the new candidates
    np.testing.assert_array_equal(polish_onsets(X, W, off + 5, previous=onsets), onsets)


def test_single_episode_input() -> None:
    """A (D, N) episode is fitted as the batch (1, D, N) holding it (seed 14, exact equality)."""
    W, C, onsets, X = _episodes(14, K=2, S=1)
    fit = fit_time_varying_synergies(X[0], 2, W.shape[2], seed=0, n_init=1, max_iter=5)
    batch = fit_time_varying_synergies(X, 2, W.shape[2], seed=0, n_init=1, max_iter=5)
    assert fit.coefficients.shape == (1, 2) and fit.onsets.shape == (1, 2)
    assert fit.W.shape == W.shape
    np.testing.assert_array_equal(fit.W, batch.W)
    np.testing.assert_array_equal(fit.coefficients, batch.coefficients)
    np.testing.assert_array_equal(fit.onsets, batch.onsets)
    # the reported R^2 is that of the reconstruction
    assert fit.r2 == pytest.approx(r_squared(X, fit.reconstruction(X.shape[2])), abs=1e-12)
    assert fit.r2 > 0.8  # a fit, not the initial guess (one episode leaves 2 synergies ambiguous)


def test_fit_is_scale_equivariant_down_to_tiny_data() -> None:
    """Data times 1e-200 (squares would underflow to 0) give the same fit, scaled (seed 14)."""
    W, C, onsets, X = _episodes(14, K=2, S=4)
    ref = fit_time_varying_synergies(X, 2, W.shape[2], seed=0, n_init=1, max_iter=8)
    tiny = fit_time_varying_synergies(X * 1e-200, 2, W.shape[2], seed=0, n_init=1, max_iter=8)
    np.testing.assert_array_equal(tiny.onsets, ref.onsets)
    # 1e-200 is no power of two: the data differ from X by round-off, so do the fits
    np.testing.assert_allclose(tiny.W, ref.W, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(tiny.coefficients * 1e200, ref.coefficients, rtol=1e-9)
    assert tiny.r2 == pytest.approx(ref.r2, abs=1e-12)
    assert ref.r2 > 0.5  # a real fit (8 iterations), not a degenerate one


def test_shift_synergy_moves_content_and_compensates_onsets() -> None:
    W, _, onsets, _ = _episodes(9)
    Wn, on = shift_synergy(W, onsets, 1, 2, 60)
    np.testing.assert_array_equal(Wn[1, :, 2:], W[1, :, :-2])
    assert np.all(Wn[1, :, :2] > 0.0)  # filled, so the multiplicative update can grow it
    np.testing.assert_array_equal(Wn[[0, 2]], W[[0, 2]])
    np.testing.assert_array_equal(on[:, 1], onsets[:, 1] - 2)
    np.testing.assert_array_equal(on[:, [0, 2]], onsets[:, [0, 2]])


def test_r_squared() -> None:
    _, _, _, X = _episodes(10)
    assert r_squared(X, X) == 1.0
    mean = X.mean(axis=(0, 2), keepdims=True) * np.ones_like(X)
    assert r_squared(X, mean) == pytest.approx(0.0, abs=1e-12)  # the per-muscle mean: R^2 = 0


def test_bad_inputs_raise_package_errors() -> None:
    W, C, onsets, X = _episodes(11)
    with pytest.raises(BoundsError, match="non-negative"):
        fit_time_varying_synergies(X - 0.1, 3, 15)
    with pytest.raises(BoundsError, match=r"time-varying synergies W must be non-negative"):
        time_varying_activation(-W, C, onsets, 60)
    with pytest.raises(BoundsError, match=r"synergy coefficients must be non-negative"):
        time_varying_activation(W, -C, onsets, 60)
    with pytest.raises(BoundsError, match="onsets"):
        time_varying_activation(W, C, onsets + 60, 60)
    with pytest.raises(ConfigError, match="integers"):
        time_varying_activation(W, C, onsets + 0.5, 60)
    with pytest.raises(ShapeError, match=r"onsets must have shape \(20, 3\), got shape \(20, 2\)"):
        time_varying_activation(W, C, onsets[:, :2], 60)
    with pytest.raises(ShapeError,
                       match=r"coefficients must have shape \(any, 3\), got shape \(20, 2\)"):
        time_varying_activation(W, C[:, :2], onsets[:, :2], 60)
    with pytest.raises(ConfigError, match=r"n_samples must be a positive integer, got 0"):
        time_varying_activation(W, C, onsets, 0)
    with pytest.raises(ConfigError, match="duration"):
        fit_time_varying_synergies(X, 3, 61)
    with pytest.raises(ConfigError, match="n_synergies"):
        fit_time_varying_synergies(X, 0, 15)
    with pytest.raises(ConfigError, match="max_shift"):
        fit_time_varying_synergies(X, 3, 15, max_shift=15)
    with pytest.raises(ConfigError, match=r"X is all zero; there is nothing to decompose"):
        fit_time_varying_synergies(np.zeros((2, 3, 20)), 1, 5)
    bad = X.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(NonFiniteError,
                       match=r"X must be finite \(no NaN or inf\), found non-finite entries at"):
        fit_time_varying_synergies(bad, 3, 15)
    with pytest.raises(ShapeError, match=r"X must have shape \(any, any, any\), got shape \(60,\)"):
        fit_time_varying_synergies(X[0, 0], 1, 5)


def _matching_pursuit_reference(X: FloatArray, W: FloatArray) -> IntArray:
    """Matching pursuit written out with loops: each synergy placed once per episode at the
    (synergy, onset) of largest correlation with the residual, subtracted with the scale
    max(phi, 0) / ||W_i||^2 (a negative correlation subtracts nothing)."""
    S, D, N = X.shape
    K, _, L = W.shape
    onsets = np.zeros((S, K), dtype=np.int64)
    for s in range(S):
        R = X[s].copy()
        free = list(range(K))
        for _ in range(K):
            best = (-np.inf, 0, 0)
            for i in free:  # (i, t) in lexicographic order: the first maximum wins
                for t in range(-(L - 1), N):
                    phi = sum(R[:, t + tau] @ W[i, :, tau] for tau in range(L) if 0 <= t + tau < N)
                    if phi > best[0]:
                        best = (phi, i, t)
            phi, i, t = best
            onsets[s, i] = t
            free.remove(i)
            scale = max(phi, 0.0) / np.sum(W[i] ** 2)
            for tau in range(L):
                if 0 <= t + tau < N:
                    R[:, t + tau] -= scale * W[i, :, tau]
    return onsets


def test_find_onsets_matches_matching_pursuit_with_nonnegative_scales() -> None:
    # wide synergies on short episodes: after the first placements the residual is negative
    # where a synergy overshoots, so later correlations can be negative at every onset
    rng = np.random.default_rng(7)
    W = rng.uniform(0.0, 1.0, (3, 2, 3))
    X = rng.uniform(0.0, 1.0, (40, 2, 3))
    np.testing.assert_array_equal(find_onsets(X, W), _matching_pursuit_reference(X, W))


def test_a_negative_correlation_subtracts_nothing() -> None:
    # By hand (D = 2 muscles, L = 2, one sample; onset -1 uses lag 1, onset 0 lag 0), X = (1, 0):
    # 1. W1 = (1, 1) at lag 0 correlates 1 at onset 0 (W2: 0, W3: 0.8): scale 1/2, residual
    #    R = (1/2, -1/2).
    # 2. W2 = (0, 1) at both lags correlates -1/2 at both onsets (W3: -1 and -1.2): placed at
    #    onset -1 (first maximum) with scale max(-1/2, 0) / 2 = 0, R unchanged.
    # 3. W3 (lag 0: (0, 2), lag 1: (0.8, 3.2)) correlates -1 at onset 0 and -1.2 at onset -1:
    #    onset 0. (With the negative scale -1/4, R = (1/2, -1/4) and W3 would go to onset -1.)
    W = np.array([[[1.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [1.0, 1.0]], [[0.0, 0.8], [2.0, 3.2]]])
    X = np.array([[[1.0], [0.0]]])
    np.testing.assert_array_equal(find_onsets(X, W), [[0, -1, 0]])


def test_fit_coefficients_is_the_nonnegative_least_squares_optimum() -> None:
    # data not generated by the synergies: for many episodes the unconstrained optimum has a
    # negative entry; each episode's answer must satisfy the KKT conditions of
    # min_{c >= 0} ||B c - x||^2 on the explicit shifted-synergy design B: c >= 0, gradient
    # g = B^T (B c - x) zero where c > 0 and >= 0 where c = 0 (tolerance 1e-9: round-off)
    rng = np.random.default_rng(11)
    K, D, L, N, S = 3, 4, 5, 12, 30
    W = rng.uniform(0.0, 1.0, (K, D, L))
    onsets = rng.integers(-2, N - 2, (S, K))
    X = rng.uniform(0.0, 1.0, (S, D, N)) * (rng.uniform(size=(S, D, N)) < 0.15)  # sparse
    C = fit_coefficients(X, W, onsets)
    n_active = 0
    for s in range(S):
        design = np.stack([time_varying_activation(W, np.eye(K)[i], onsets[s], N).ravel()
                           for i in range(K)], axis=1)
        g = design.T @ (design @ C[s] - X[s].ravel())
        assert np.all(C[s] >= 0.0)
        assert np.all(np.abs(g[C[s] > 1e-12]) < 1e-9), (s, C[s], g)
        assert np.all(g[C[s] <= 1e-12] > -1e-9), (s, C[s], g)
        unconstrained = np.linalg.lstsq(design, X[s].ravel(), rcond=None)[0]
        n_active += int(np.any(unconstrained < 0.0))
    assert n_active >= 10  # the constrained branch is exercised (15 of 30 episodes)


def test_onset_polishing_lets_one_start_recover_exact_data() -> None:
    # seed 7: matching pursuit alone leaves onsets off by a sample (R^2 0.987 without the
    # polishing step); with it, one start reaches the exact data (R^2 > 0.999)
    W, C, onsets, X = _episodes(7)
    fit = fit_time_varying_synergies(X, 3, W.shape[2], seed=0, n_init=1)
    assert fit.r2 > 0.999, fit.r2


def test_the_best_of_several_starts_is_kept() -> None:
    # 4 synergies, 10 episodes: the first start ends in a poor local optimum (R^2 0.74), the
    # best of three reaches the exact data; n_init = 3 begins with the same first start
    W, C, onsets, X = _episodes(5, K=4, S=10)
    one = fit_time_varying_synergies(X, 4, W.shape[2], seed=0, n_init=1, max_iter=30)
    three = fit_time_varying_synergies(X, 4, W.shape[2], seed=0, n_init=3, max_iter=30)
    assert one.r2 < 0.9 and three.r2 > 0.999, (one.r2, three.r2)
