"""Time-varying synergies (ch. 5.2.4): argument boundaries and the degenerate cases of each step.

Written against the surviving mutants of ``make mutation`` on ``time_varying.py`` and the
inner steps of ``time_varying_fit.py`` (README, Development): the documented ranges are
checked at both ends, messages in full, and each inner step (matching pursuit, non-negative
scalings, multiplicative update, normalization, shifts, onset polishing) on the inputs where
its guard acts.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.movement.synergies.time_varying import (
    activation_unchecked,
    find_onsets,
    fit_coefficients,
    r_squared,
    time_varying_activation,
    update_waveforms,
)

K, D, L, N = 2, 3, 4, 10


def _bursts(scale: float = 1.0) -> np.ndarray:
    rng = np.random.default_rng(0)
    return scale * rng.uniform(0.1, 1.0, (K, D, L))


def test_activation_ranges_at_both_ends() -> None:
    W = _bursts()
    c = np.array([1.0, 0.5])
    # onsets -(L-1) and N-1: only one sample of each synergy overlaps the episode
    a = time_varying_activation(W, c, [-(L - 1), N - 1], N)
    np.testing.assert_allclose(a[:, 0], W[0, :, L - 1], rtol=1e-15)
    np.testing.assert_allclose(a[:, N - 1], 0.5 * W[1, :, 0], rtol=1e-15)
    assert time_varying_activation(W, c, [0, 0], 1).shape == (D, 1)  # N = 1 is valid
    assert time_varying_activation(np.ones((1, 1, 1)), [2.0], [0], 3).tolist() == [[2.0, 0, 0]]
    msg = r"^onsets must lie in -3 \.\. 9 \(overlap the episode\)$"
    for bad in ([-L, 0], [0, N]):
        with pytest.raises(BoundsError, match=msg):
            time_varying_activation(W, c, bad, N)
    with pytest.raises(ConfigError, match=r"^onsets must be integers \(sample indices\)$"):
        time_varying_activation(W, c, [0.5, 0], N)
    for n in (0, True):
        with pytest.raises(ConfigError, match=rf"^n_samples must be a positive integer, got {n}$"):
            time_varying_activation(W, c, [0, 0], n)


def test_activation_arguments_are_named() -> None:
    W, c = _bursts(), np.array([1.0, 0.5])
    shape3 = r"^W must have shape \(any, any, any\), got shape "
    with pytest.raises(ShapeError, match=shape3 + r"\(3, 4\)$"):
        time_varying_activation(W[0], c, [0, 0], N)
    with pytest.raises(ShapeError, match=shape3 + r"\(0, 3, 4\)$"):
        time_varying_activation(W[:0], c[:0], np.zeros(0), N)
    with pytest.raises(BoundsError, match=r"^time-varying synergies W must be non-negative$"):
        time_varying_activation(-W, c, [0, 0], N)
    with pytest.raises(NonFiniteError, match=r"^coefficients must be finite"):
        time_varying_activation(W, [np.nan, 1.0], [0, 0], N)
    with pytest.raises(BoundsError, match=r"^synergy coefficients must be non-negative$"):
        time_varying_activation(W, [-1.0, 1.0], [0, 0], N)


def test_r_squared_shapes_and_one_episode() -> None:
    rng = np.random.default_rng(1)
    X = rng.uniform(0.0, 1.0, (D, N))
    Xh = X + 0.1 * rng.standard_normal((D, N))
    # one episode (D, N): 1 - SSE / SST about each muscle's mean (tolerance 1e-12)
    ref = 1.0 - np.sum((X - Xh) ** 2) / np.sum((X - X.mean(axis=1, keepdims=True)) ** 2)
    assert r_squared(X, Xh) == pytest.approx(ref, rel=1e-12)
    with pytest.raises(ShapeError, match=r"^X must have shape \(any, any\), got shape \(10,\)$"):
        r_squared(X[0], Xh[0])
    with pytest.raises(ShapeError, match=r"^X_hat must have shape \(3, 10\)"):
        r_squared(X, Xh[:, :-1])
    with pytest.raises(NonFiniteError, match=r"^X must be finite"):
        r_squared(np.full((D, N), np.nan), Xh)


def test_find_onsets_does_not_depend_on_the_synergies_scale() -> None:
    # two copies of one synergy at onsets 2 and 9 with scalings 1 and 0.5: the second onset is
    # found only if the first match is removed in full (phi / ||W_i||^2), for any norm of W_i
    rng = np.random.default_rng(3)
    w = rng.uniform(0.1, 1.0, (1, D, 6))
    X = activation_unchecked(np.concatenate([w, w]), np.array([[1.0, 0.5]]),
                             np.array([[2, 9]]), 16)
    for scale in (1.0, 0.1, 5.0):
        np.testing.assert_array_equal(find_onsets(X, scale * np.concatenate([w, w])), [[2, 9]])


def test_fit_coefficients_on_degenerate_and_tiny_designs() -> None:
    # two identical synergies at one onset: a singular Gram matrix, which the ridge
    # 1e-12 tr(G) makes solvable at every scale of the data (reconstruction to 1e-9)
    w = _bursts()[:1]
    for scale in (1e-8, 1.0, 1e4):
        W = np.concatenate([w, w]) * scale
        on = np.array([[1, 1]])
        X = activation_unchecked(W, np.array([[0.7, 0.0]]), on, N)
        C = fit_coefficients(X, W, on)
        assert np.all(np.isfinite(C)) and np.all(C >= 0.0)
        np.testing.assert_allclose(activation_unchecked(W, C, on, N), X, rtol=1e-9,
                                   atol=1e-9 * np.abs(X).max())


def test_fit_coefficients_nnls_branch_on_a_singular_gram_matrix() -> None:
    # synergies (w, w, v) at one onset, v = w * pattern and X = w - 0.2 v >= 0: the
    # unconstrained optimum has c_v = -0.2, so the NNLS branch runs on a singular Gram matrix
    # made positive definite by the ridge; the optimum puts c_v = 0 and projects X on w
    # (tolerance 1e-9 relative)
    rng = np.random.default_rng(5)
    w = _bursts()[:1]
    v = w * rng.uniform(0.0, 1.0, w.shape)
    W = np.concatenate([w, w, v])
    on = np.array([[1, 1, 1]])
    X = activation_unchecked(W, np.array([[1.0, 0.0, -0.2]]), on, N)
    assert np.all(X >= 0.0)
    C = fit_coefficients(X, W, on)
    assert np.all(C >= 0.0) and C[0, 2] == 0.0
    shifted = activation_unchecked(w, np.ones((1, 1)), on[:, :1], N)
    assert C[0, 0] + C[0, 1] == pytest.approx(np.sum(X * shifted) / np.sum(shifted**2), rel=1e-9)


def test_update_leaves_waveforms_without_data_unchanged() -> None:
    # synergy 1 has zero scaling in every episode: its denominator is 0 and it stays as is
    rng = np.random.default_rng(4)
    W = _bursts()
    C = np.array([[1.0, 0.0], [0.5, 0.0]])
    on = np.array([[0, 2], [N - 1, 3]])  # includes the last onset: windows run past the end
    X = activation_unchecked(W, C, on, N) + 0.1 * rng.uniform(0.0, 1.0, (2, D, N))
    W1 = update_waveforms(X, W, C, on)
    np.testing.assert_array_equal(W1[1], W[1])
    assert np.all(W1[0] > 0.0) and not np.allclose(W1[0], W[0])
    # the Lee-Seung step does not increase the squared error (tolerance 1e-12 relative)
    err = [np.sum((X - activation_unchecked(V, C, on, N)) ** 2) for V in (W, W1)]
    assert err[1] <= err[0] * (1 + 1e-12)


def test_normalize_and_inner_error() -> None:
    from ocskills.movement.synergies.time_varying_fit import _inner_updates, _normalize

    W = _bursts()
    W[0] *= 0.5 / np.linalg.norm(W[0])  # norm 0.5 (below 1) and 3 (above)
    W[1] *= 3.0 / np.linalg.norm(W[1])
    C = np.array([[1.0, 2.0]])
    Wn, Cn = _normalize(W, C)
    np.testing.assert_allclose(np.sqrt(np.sum(Wn**2, axis=(1, 2))), 1.0, rtol=1e-14)
    np.testing.assert_allclose(Cn, [[0.5, 6.0]], rtol=1e-14)  # the scale moves into C
    Z, Cz = _normalize(np.concatenate([W[:1], np.zeros((1, D, L))]), C)
    np.testing.assert_array_equal(Z[1], 0.0)
    assert Cz[0, 1] == 2.0  # an all-zero synergy keeps its scaling
    rng = np.random.default_rng(6)
    X = rng.uniform(0.0, 1.0, (2, D, N))
    on = np.array([[0, 3], [2, 5]])
    W2, C2, err = _inner_updates(X, _bursts(), on, 1)
    assert err == pytest.approx(np.sum((X - activation_unchecked(W2, C2, on, N)) ** 2), rel=1e-12)


def test_shift_synergy_fill_and_clipped_onsets() -> None:
    from ocskills.movement.synergies.time_varying_fit import shift_synergy

    W = _bursts()
    on = np.array([[-(L - 1), N - 1]])
    fill = 0.1 * np.mean(W[0]) + 1e-12
    Wp, onp = shift_synergy(W, on, 0, 1, N)  # by +1: onsets - 1, clipped at -(L-1)
    np.testing.assert_array_equal(Wp[0, :, 1:], W[0, :, :-1])
    np.testing.assert_allclose(Wp[0, :, 0], fill, rtol=1e-15)
    np.testing.assert_array_equal(onp, [[-(L - 1), N - 1]])
    np.testing.assert_array_equal(Wp[1], W[1])
    Wm, onm = shift_synergy(W, on, 1, -1, N)  # by -1: onsets + 1, clipped at N-1
    np.testing.assert_array_equal(Wm[1, :, :-1], W[1, :, 1:])
    np.testing.assert_allclose(Wm[1, :, -1], 0.1 * np.mean(W[1]) + 1e-12, rtol=1e-15)
    np.testing.assert_array_equal(onm, [[-(L - 1), N - 1]])
    _, on2 = shift_synergy(W, np.array([[-(L - 2), N - 2]]), 0, 1, N)
    np.testing.assert_array_equal(on2, [[-(L - 1), N - 2]])
    _, on3 = shift_synergy(W, np.array([[-(L - 2), N - 2]]), 1, -1, N)
    np.testing.assert_array_equal(on3, [[-(L - 2), N - 1]])
    W0, on0 = shift_synergy(W, on, 0, 0, N)  # by 0: unchanged copies (not the fill value)
    np.testing.assert_array_equal(W0, W)
    np.testing.assert_array_equal(on0, on)
    assert W0 is not W and on0 is not on


def test_polish_onsets_at_the_ends_of_the_range() -> None:
    from ocskills.movement.synergies.time_varying_fit import polish_onsets

    # exact data with onsets at -(L-1) and N-1: error 0, no candidate is better, and the
    # candidates one step outside the range are clipped (not evaluated out of range)
    W = _bursts()
    on = np.array([[-(L - 1), N - 1]])
    X = activation_unchecked(W, np.array([[1.0, 0.7]]), on, N)
    np.testing.assert_array_equal(polish_onsets(X, W, on), on)
