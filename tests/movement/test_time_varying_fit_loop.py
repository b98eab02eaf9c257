"""The outer loop of the time-varying synergy fit (ch. 5.2.4, d'Avella et al. 2003), on small data.

Each test is a fraction of a second, so that mutation testing can run them for every mutant of
``fit_time_varying_synergies``, ``_fit_once``, ``_best_shift``, ``_initial_waveforms`` and
``TimeVaryingFit.reconstruction`` (README, Development; the recovery tests of
``test_time_varying_synergies.py`` take 3-13 s each). What they check: the random starts are
data windows plus bounded noise, drawn from the seed in a stated order; the best of ``n_init``
starts is kept; the stopping rule (``_PATIENCE`` stalled iterations, ``max_iter``) and the
tolerance's scale (``tol`` times the centred sum of squares); the shift moves are the best
improving ones; the reported fit is the one scaled back, unit-norm and with its own ``R^2``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray, IntArray
from ocskills.movement.synergies import time_varying_fit as tvf
from ocskills.movement.synergies.time_varying import r_squared, time_varying_activation
from ocskills.movement.synergies.time_varying_fit import (
    TimeVaryingFit,
    fit_time_varying_synergies,
    shift_synergy,
)

K, D, L, N, S = 2, 3, 5, 14, 5


def _data(seed: int = 3) -> tuple[FloatArray, FloatArray, IntArray, FloatArray]:
    """Exact data from K bursts (S, D, N), scalings in [0.5, 2], onsets inside the episodes."""
    rng = np.random.default_rng(seed)
    tau = np.arange(L)
    W = np.zeros((K, D, L))
    for i in range(K):
        centers = rng.uniform(0.5, L - 1.5, D)
        W[i] = rng.uniform(0.3, 1.0, (D, 1)) * np.exp(-0.5 * (tau - centers[:, None]) ** 2)
    W /= np.sqrt(np.sum(W**2, axis=(1, 2)))[:, None, None]
    C = rng.uniform(0.5, 2.0, (S, K))
    onsets = rng.integers(0, N - L + 1, (S, K))
    return W, C, onsets, time_varying_activation(W, C, onsets, N)


def test_initial_waveforms_are_data_windows_plus_bounded_noise() -> None:
    # seed 11: the draws are (episode, start) for each synergy, then the uniform noise; each
    # start is the window plus noise in [0, 0.1 max X) plus 1e-12 (all entries > 0)
    X = _data()[3] * 3.0
    W0 = tvf._initial_waveforms(X, (K, D, L), np.random.default_rng(11))
    rng = np.random.default_rng(11)
    ep, start = rng.integers(0, S, K), rng.integers(0, N - L + 1, K)
    noise = 0.1 * (np.max(X) + 1e-300) * rng.uniform(0.0, 1.0, (K, D, L)) + 1e-12
    windows = np.stack([X[e, :, t:t + L] for e, t in zip(ep, start, strict=True)])
    np.testing.assert_allclose(W0, windows + noise, rtol=1e-15, atol=0)
    assert W0.shape == (K, D, L) and np.all(W0 > 0.0)
    # data windows of all-zero data still give strictly positive starts
    W0z = tvf._initial_waveforms(np.zeros((S, D, N)), (K, D, L), np.random.default_rng(0))
    assert np.all(W0z >= 1e-12) and np.all(W0z < 1e-11)


def test_the_best_of_n_init_starts_is_kept_and_the_starts_follow_the_seed(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # a spy on _fit_once sees n_init starts drawn in order from one generator (seed 4), each
    # run from its own start; the returned fit is the run with the smallest error, even if
    # that is the last one
    X = _data()[3]
    calls: list[tuple[FloatArray, float]] = []
    real = tvf._fit_once

    def spy(Xs: FloatArray, W0: FloatArray, *args: Any) -> Any:
        out = real(Xs, W0, *args)
        calls.append((W0.copy(), out[3]))
        return out

    monkeypatch.setattr(tvf, "_fit_once", spy)
    fit = fit_time_varying_synergies(X, K, L, seed=4, n_init=4, max_iter=4)
    assert len(calls) == 4
    rng = np.random.default_rng(4)
    for W0, _ in calls:
        np.testing.assert_array_equal(W0, tvf._initial_waveforms(X / _scale(X), (K, D, L), rng))
    errors = [sse for _, sse in calls]
    best = int(np.argmin(errors))
    assert len(set(errors)) == 4  # four different local results: the choice matters
    Xs = X / _scale(X)
    assert np.sum((Xs - time_varying_activation(fit.W, fit.coefficients / _scale(X), fit.onsets,
                                                 N)) ** 2) == pytest.approx(errors[best],
                                                                            rel=1e-12)
    # the best run is kept whichever position it has (rigged errors; W holds the run's index)
    vals: list[float] = []

    def rigged_sse(Xs: FloatArray, W0: FloatArray, *args: Any) -> Any:
        k = len(calls)
        calls.append((W0, vals[k]))
        return np.full_like(W0, k), np.ones((S, K)), np.zeros((S, K), int), vals[k], 1, True

    monkeypatch.setattr(tvf, "_fit_once", rigged_sse)
    for errors_, kept in (([5.0, 4.0, 3.0, 1.0], 3), ([2.0, 1.0, 3.0], 1), ([1.0, 1.0], 0),
                          ([1.0, 2.0], 0)):
        calls.clear()
        vals[:] = errors_
        fit = fit_time_varying_synergies(X, K, L, seed=4, n_init=len(errors_), max_iter=2)
        assert len(calls) == len(errors_)
        assert np.all(fit.W == kept), (errors_, fit.W.ravel()[0])  # ties keep the first


def _scale(X: FloatArray) -> float:
    """The power-of-two scale the fit divides the data by."""
    return float(2.0 ** np.floor(np.log2(np.max(X))))


def test_the_fit_is_reported_scaled_back_unit_norm_and_with_its_own_r2() -> None:
    # data times 3 (not a power of two; scale 2): W unit Frobenius norm per synergy, C >= 0 in
    # the data's units, R^2 that of the returned reconstruction (round-off), onsets integers
    W, C, onsets, X = _data()
    X3 = 3.0 * X
    fit = fit_time_varying_synergies(X3, K, L, seed=0, n_init=1, max_iter=15)
    assert isinstance(fit, TimeVaryingFit)
    np.testing.assert_allclose(np.sum(fit.W**2, axis=(1, 2)), 1.0, rtol=1e-12)
    assert np.all(fit.W >= 0.0) and np.all(fit.coefficients >= 0.0)
    assert fit.onsets.dtype.kind == "i"
    rec = fit.reconstruction(N)
    np.testing.assert_array_equal(rec, time_varying_activation(fit.W, fit.coefficients,
                                                                fit.onsets, N))
    assert fit.r2 == pytest.approx(r_squared(X3, rec), abs=1e-12)
    assert fit.r2 > 0.97  # a fit of exact data (seed 0, two starts), in the data's units
    # the same data in other units: the same synergies and onsets, scalings in those units
    # (exact for a power of two: the fit divides by a power-of-two scale)
    fit8 = fit_time_varying_synergies(8.0 * X3, K, L, seed=0, n_init=1, max_iter=15)
    np.testing.assert_array_equal(fit8.W, fit.W)
    np.testing.assert_array_equal(fit8.coefficients, 8.0 * fit.coefficients)
    np.testing.assert_array_equal(fit8.onsets, fit.onsets)
    # the reconstruction has as many samples as asked, also more than the data's
    assert fit.reconstruction(N + 3).shape == (S, D, N + 3)


def test_stopping_rule_patience_max_iter_and_convergence_flag() -> None:
    # a huge tol: no iteration after the first counts as an improvement, so the run stops after
    # the first plus _PATIENCE stalled iterations, converged; max_iter below that: not converged
    X = _data()[3]
    assert tvf._PATIENCE == 3
    stop = fit_time_varying_synergies(X, K, L, seed=0, n_init=1, max_iter=50, tol=1e9)
    assert (stop.n_iter, stop.converged) == (tvf._PATIENCE + 1, True)
    short = fit_time_varying_synergies(X, K, L, seed=0, n_init=1, max_iter=3, tol=1e9)
    assert (short.n_iter, short.converged) == (3, False)
    one = fit_time_varying_synergies(X, K, L, seed=0, n_init=1, max_iter=1)
    assert (one.n_iter, one.converged) == (1, False)
    # tol = 0 and no shifts: runs until the error stops decreasing, later than with tol = 1e9
    # and not past max_iter
    long = fit_time_varying_synergies(X, K, L, seed=0, n_init=1, max_iter=60, tol=0.0,
                                      max_shift=0)
    assert tvf._PATIENCE + 1 < long.n_iter <= 60
    assert long.r2 >= stop.r2 - 1e-12
    # max_iter counts iterations of the best run, not of all starts
    many = fit_time_varying_synergies(X, K, L, seed=0, n_init=3, max_iter=3, tol=1e9)
    assert many.n_iter == 3


def test_tol_is_an_r2_change_scaled_by_the_centred_sum_of_squares(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # _fit_once receives tol * sum over muscles of the centred squares of the scaled data
    # (R^2 = 1 - SSE / SST, so an R^2 change of tol is an SSE change of tol * SST), also in
    # units where the data are tiny
    X = _data()[3] * 1e-7
    seen: list[tuple[int, float, int, int]] = []

    def spy(Xs: FloatArray, W0: FloatArray, max_iter: int, tol: float, n_inner: int,
            max_shift: int) -> Any:
        seen.append((max_iter, tol, n_inner, max_shift))
        W = W0 / np.sqrt(np.sum(W0**2, axis=(1, 2)))[:, None, None]
        return W, np.ones((S, K)), np.zeros((S, K), dtype=int), 1.0, 1, True

    monkeypatch.setattr(tvf, "_fit_once", spy)
    fit_time_varying_synergies(X, K, L, seed=0, n_init=2, max_iter=7, tol=1e-3, n_inner=4,
                               max_shift=1)
    Xs = X / _scale(X)
    flat = np.moveaxis(Xs, 1, 0).reshape(D, -1)
    sst = np.sum((flat - flat.mean(axis=1, keepdims=True)) ** 2)
    assert len(seen) == 2
    for max_iter, tol, n_inner, max_shift in seen:
        assert (max_iter, n_inner, max_shift) == (7, 4, 1)
        assert tol == pytest.approx(1e-3 * sst, rel=1e-14)
        assert sst != pytest.approx(np.sum(Xs**2), rel=1e-3)  # centring matters on these data


def test_best_shift_is_the_best_improving_move() -> None:
    # from a state whose synergy 0 sits two samples late in its window (content cut), the
    # returned move equals a brute force over synergies and shifts 1..max_shift either way of
    # shift_synergy + the inner updates: the smallest error below sse - tol; None when no move
    # improves by more than tol
    W, C, onsets, X = _data()
    Wc, oc = shift_synergy(W, onsets, 0, 2, N)
    state = tvf._inner_updates(X, Wc, oc, 5)
    start = (state[0], state[1], oc, state[2])
    found = tvf._best_shift(X, start, 5, 0.0, 2)
    assert found is not None
    brute = []
    for i in range(K):
        for delta in (-2, -1, 1, 2):
            Ws, os_ = shift_synergy(start[0], oc, i, delta, N)
            Wn, Cn, sse = tvf._inner_updates(X, Ws, os_, 5)
            brute.append((sse, i, delta, Wn, Cn, os_))
    sse, i, delta, Wn, Cn, os_ = min(brute, key=lambda b: b[0])
    assert (i, delta) == (0, -2)  # the move that undoes the displacement
    assert found[3] == sse and found[3] < start[3]
    np.testing.assert_array_equal(found[0], Wn)
    np.testing.assert_array_equal(found[1], Cn)
    np.testing.assert_array_equal(found[2], os_)
    # only moves better by more than tol count
    assert tvf._best_shift(X, start, 5, start[3] - sse + 1e-9, 2) is None
    assert tvf._best_shift(X, start, 5, start[3] - sse - 1e-9, 2) is not None
    # max_shift = 1 does not reach the move of 2 samples, and 0 tries nothing
    one = tvf._best_shift(X, start, 5, 0.0, 1)
    assert one is None or one[3] > sse
    assert tvf._best_shift(X, start, 5, 0.0, 0) is None


def test_shift_moves_are_used_when_the_error_stalls(monkeypatch: pytest.MonkeyPatch) -> None:
    # _fit_once calls _best_shift once the error has stalled _PATIENCE times; when it returns
    # a move, the iteration continues from it (and its error is the new best); None stops it
    X = _data()[3]
    W0 = tvf._initial_waveforms(X, (K, D, L), np.random.default_rng(0))
    calls: list[float] = []
    real = tvf._best_shift

    def spy(*args: Any) -> Any:
        out = real(*args)
        calls.append(args[1][3])
        return out

    monkeypatch.setattr(tvf, "_best_shift", spy)
    W, C, on, sse, it, conv = tvf._fit_once(X, W0, 50, 1e9, 3, 2)
    assert conv and len(calls) >= 1
    # with tol = 1e9 no shift improves by more: one call, after the first stall
    assert len(calls) == 1 and it == tvf._PATIENCE + 1
    # a forced move restarts the count: the run goes on for _PATIENCE more iterations
    moved = iter([True])

    def force(Xs: FloatArray, state: Any, n_inner: int, tol: float, max_shift: int) -> Any:
        if next(moved, False):
            Ws, os_ = shift_synergy(state[0], state[2], 0, 1, N)
            Wn, Cn, s = tvf._inner_updates(Xs, Ws, os_, n_inner)
            return Wn, Cn, os_, s
        return None

    monkeypatch.setattr(tvf, "_best_shift", force)
    W, C, on, sse, it, conv = tvf._fit_once(X, W0, 50, 1e9, 3, 2)
    assert conv and it == 2 * tvf._PATIENCE + 1
    # the returned error is that of the returned state
    err = np.sum((X - time_varying_activation(W, C, on, N)) ** 2)
    assert sse == pytest.approx(err, rel=1e-12)


def test_fit_once_keeps_the_best_state_and_normalizes_the_start() -> None:
    # the start is normalized (a start times 7 gives the same run, round-off); the returned
    # error is the smallest over the iterations (never above that after the first)
    X = _data()[3]
    W0 = tvf._initial_waveforms(X, (K, D, L), np.random.default_rng(2))
    a = tvf._fit_once(X, W0, 8, 0.0, 3, 0)
    b = tvf._fit_once(X, 7.0 * W0, 8, 0.0, 3, 0)
    np.testing.assert_allclose(b[0], a[0], rtol=1e-9, atol=1e-12)
    assert b[2].tolist() == a[2].tolist() and b[4] == a[4]
    first = tvf._fit_once(X, W0, 1, 0.0, 3, 0)
    assert a[3] <= first[3]
    assert (first[4], first[5]) == (1, False)
    with pytest.raises(ConfigError, match=r"^max_iter must be >= 1$"):
        tvf._fit_once(X, W0, 0, 0.0, 3, 0)


def test_fit_settings_reach_the_runs_and_are_checked() -> None:
    # n_inner changes the result (it is passed on); max_shift must be below the duration
    X = _data()[3]
    a = fit_time_varying_synergies(X, K, L, seed=0, n_init=1, max_iter=4, n_inner=1)
    b = fit_time_varying_synergies(X, K, L, seed=0, n_init=1, max_iter=4, n_inner=6)
    assert not np.array_equal(a.W, b.W)
    c = fit_time_varying_synergies(X, K, L, seed=1, n_init=1, max_iter=4, n_inner=1)
    assert not np.array_equal(a.W, c.W)  # the seed reaches the starts
    d = fit_time_varying_synergies(X, K, L, n_init=1, max_iter=4, n_inner=1)
    np.testing.assert_array_equal(d.W, a.W)  # seed 0 by default
    fit_time_varying_synergies(X, K, L, n_init=1, max_iter=2, max_shift=L - 1)
    with pytest.raises(ConfigError, match=rf"^max_shift must be an integer in 0..{L - 1}, "
                                          rf"got {L}$"):
        fit_time_varying_synergies(X, K, L, max_shift=L)
    with pytest.raises(ConfigError, match=r"^max_shift must be an integer in 0..4, got -1$"):
        fit_time_varying_synergies(X, K, L, max_shift=-1)
    with pytest.raises(ConfigError, match=r"^max_shift must be an integer in 0..4, got True$"):
        fit_time_varying_synergies(X, K, L, max_shift=True)
    with pytest.raises(ConfigError, match=r"^max_shift must be an integer in 0..4, got 1.0$"):
        fit_time_varying_synergies(X, K, L, max_shift=1.0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^duration must be an integer 1..14, got 15$"):
        fit_time_varying_synergies(X, K, N + 1)
    fit_time_varying_synergies(X, K, N, n_init=1, max_iter=1, max_shift=0)  # L = N allowed
    for name in ("n_synergies", "n_init", "max_iter", "n_inner"):
        kwargs: dict[str, Any] = {"n_synergies": K, "duration": L, name: 0}
        with pytest.raises(ConfigError, match=rf"^{name} must be an integer >= 1, got 0$"):
            fit_time_varying_synergies(X, **kwargs)
    with pytest.raises(ConfigError, match=r"^tol must be a non-negative number, got -1e-09$"):
        fit_time_varying_synergies(X, K, L, tol=-1e-9)
    with pytest.raises(ConfigError, match=r"^tol must be a non-negative number, got inf$"):
        fit_time_varying_synergies(X, K, L, tol=np.inf)
    with pytest.raises(ConfigError, match=r"^X is all zero; there is nothing to decompose$"):
        fit_time_varying_synergies(np.zeros((S, D, N)), K, L)


def test_input_messages_in_full() -> None:
    # anchored messages: the array's name, the negative-data check before any step runs (an
    # inner step would refuse negative data too, with another message), integers for counts
    X = _data()[3]
    with pytest.raises(BoundsError, match=r"^time-varying synergies need non-negative data "
                                          r"\(muscle activations\)$"):
        fit_time_varying_synergies(X - 0.01, K, L)
    bad = X.copy()
    bad[1, 2, 3] = np.inf
    with pytest.raises(NonFiniteError, match=r"^X must be finite"):
        fit_time_varying_synergies(bad, K, L)
    with pytest.raises(ShapeError, match=r"^X must have shape \(any, any, any\), got shape "
                                         r"\(1, 5, 3, 14\)$"):
        fit_time_varying_synergies(X[None], K, L)
    for bad_count in (True, 2.0, 2.5):
        with pytest.raises(ConfigError, match=rf"^n_synergies must be an integer >= 1, got "
                                              rf"{bad_count!r}$"):
            fit_time_varying_synergies(X, bad_count, L)  # type: ignore[arg-type]
    fit_time_varying_synergies(X, np.int64(K), np.int64(L), n_init=1,  # type: ignore[arg-type]
                               max_iter=1)  # numpy integers are accepted


def test_documented_defaults_reach_the_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    # n_init = 5 starts, max_iter = 100, n_inner = 10, max_shift = 2 (the docstring's defaults),
    # on a stub run; tol = 1e-5 R^2 scaled by the centred sum of squares, which is below 1 on
    # these nearly constant data (so a floor of 1 instead of 1e-300 would show)
    seen: list[tuple[int, float, int, int]] = []

    def stub(Xs: FloatArray, W0: FloatArray, max_iter: int, tol: float, n_inner: int,
             max_shift: int) -> Any:
        seen.append((max_iter, tol, n_inner, max_shift))
        return W0, np.ones((S, K)), np.zeros((S, K), dtype=int), 1.0, 1, True

    monkeypatch.setattr(tvf, "_fit_once", stub)
    X = 1.0 + 0.01 * _data()[3]
    fit_time_varying_synergies(X, K, L)
    Xs = X / _scale(X)
    flat = np.moveaxis(Xs, 1, 0).reshape(D, -1)
    sst = np.sum((flat - flat.mean(axis=1, keepdims=True)) ** 2)
    assert sst < 0.1
    assert len(seen) == 5
    for max_iter, tol, n_inner, max_shift in seen:
        assert (max_iter, n_inner, max_shift) == (100, 10, 2)
        assert tol == pytest.approx(1e-5 * sst, rel=1e-14)


def test_previous_onsets_reach_the_polishing_step(monkeypatch: pytest.MonkeyPatch) -> None:
    # step 1 of each iteration polishes the greedy onsets against the previous iteration's
    # (none in the first iteration)
    X = _data()[3]
    W0 = tvf._initial_waveforms(X, (K, D, L), np.random.default_rng(0))
    previous: list[IntArray | None] = []
    returned: list[IntArray] = []
    real = tvf.polish_onsets

    def spy(Xs: FloatArray, W: FloatArray, onsets: IntArray,
            prev: IntArray | None = None) -> IntArray:
        previous.append(None if prev is None else prev.copy())
        out = real(Xs, W, onsets, prev)
        returned.append(out.copy())
        return out

    monkeypatch.setattr(tvf, "polish_onsets", spy)
    tvf._fit_once(X, W0, 4, 0.0, 2, 0)
    assert previous[0] is None and len(previous) >= 3
    for prev, out in zip(previous[1:], returned[:-1], strict=True):
        assert prev is not None
        np.testing.assert_array_equal(prev, out)


def test_a_rising_error_stops_after_patience_more_iterations(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # rigged inner updates whose error rises after the first iteration: the best state (the
    # first) is kept, and the run stops after _PATIENCE worse iterations, converged; with an
    # error that falls by more than tol each time it runs to max_iter
    X = _data()[3]
    W0 = tvf._initial_waveforms(X, (K, D, L), np.random.default_rng(0))
    for head, stop, conv in (([1.0], 4, True), ([12.0 - k for k in range(12)], 12, False),
                             ([3.0, 2.0, 4.0, 1.0], 7, True)):
        errors = head + [10.0 + k for k in range(12 - len(head))]  # 12 values for max_iter 12
        it = iter(errors)

        def rigged(Xs: FloatArray, W: FloatArray, onsets: IntArray, n_inner: int,
                   err: Any = it) -> Any:
            e = next(err)
            return np.full_like(W, e), np.ones((S, K)), e

        monkeypatch.setattr(tvf, "_inner_updates", rigged)
        monkeypatch.setattr(tvf, "_best_shift", lambda *a: None)
        W, C, on, sse, n_iter, converged = tvf._fit_once(X, W0, 12, 0.5, 1, 1)
        assert (n_iter, converged) == (stop, conv), errors
        assert sse == min(errors[:n_iter]) and np.all(W == sse)


def test_best_shift_tries_every_shift_up_to_max_shift(monkeypatch: pytest.MonkeyPatch) -> None:
    # each synergy is moved by -max_shift .. max_shift samples, 0 excepted, once each
    W, C, onsets, X = _data()
    tried: list[tuple[int, int]] = []
    real = tvf.shift_synergy

    def spy(Wa: FloatArray, on: IntArray, i: int, delta: int, n: int) -> Any:
        tried.append((i, delta))
        return real(Wa, on, i, delta, n)

    monkeypatch.setattr(tvf, "shift_synergy", spy)
    state = tvf._inner_updates(X, W, onsets, 1)
    for m in (1, 3):
        tried.clear()
        tvf._best_shift(X, (state[0], state[1], onsets, state[2]), 1, 0.0, m)
        assert sorted(tried) == sorted((i, d) for i in range(K) for d in range(-m, m + 1) if d)
