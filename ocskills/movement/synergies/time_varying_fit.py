r"""Fitting time-varying muscle synergies (ch. 5.2.4): the alternating algorithm of d'Avella et al.

For episodes ``X`` (S, D, N) and ``K`` synergies of ``L`` samples, each iteration

1. finds the onsets by matching pursuit
   (:func:`~ocskills.movement.synergies.time_varying.find_onsets`), then improves them per
   episode (:func:`polish_onsets`: keep the previous iteration's onsets where they fit better,
   and move single onsets by one sample where that lowers the episode's error),
2. fits the scalings by non-negative least squares
   (:func:`~ocskills.movement.synergies.time_varying.fit_coefficients`),
3. updates the synergies multiplicatively
   (:func:`~ocskills.movement.synergies.time_varying.update_waveforms`), then rescales each to
   unit Frobenius norm (the scale moves into the coefficients); steps 2-3 repeat ``n_inner``
   times per onset search.

Iterations stop when :math:`R^2` has improved by less than ``tol`` for 3 iterations. A synergy
that is small near the edges of its window is determined only up to a shift inside the window
(the onsets compensate), and the multiplicative update cannot slide a synergy that converged
shifted and cut off; so before stopping, shifts of each synergy by up to ``max_shift`` samples
(:func:`shift_synergy`) are tried and the best improving one is kept. Several initializations
(random data windows plus noise) are run and the fit with the smallest error is returned.

Reference: A. d'Avella, P. Saltiel, E. Bizzi (2003), Combinations of muscle synergies in the
construction of a natural motor behavior, Nature Neuroscience 6(3):300-308, doi:10.1038/nn1010.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.synergies.time_varying import (
    IntArray,
    activation_unchecked,
    find_onsets,
    fit_coefficients,
    r_squared,
    time_varying_activation,
    update_waveforms,
)

#: Iterations without an improvement of R^2 above ``tol`` before a run stops.
_PATIENCE = 3


@dataclass(frozen=True)
class TimeVaryingFit:
    r"""Time-varying synergies fitted to episodes ``X`` (S, D, N).

    Attributes
    ----------
    W : ndarray, shape (K, D, L)
        Synergies, non-negative, unit Frobenius norm each.
    coefficients : ndarray, shape (S, K)
        Scalings :math:`c_{si} \ge 0`.
    onsets : ndarray of int, shape (S, K)
        Onsets :math:`t_{si}` [samples].
    r2 : float
        :func:`r_squared` of the reconstruction.
    n_iter : int
        Iterations of the best run.
    converged : bool
        The best run met ``tol`` before ``max_iter``.
    """

    W: FloatArray
    coefficients: FloatArray
    onsets: IntArray
    r2: float
    n_iter: int
    converged: bool

    def reconstruction(self, n_samples: int) -> FloatArray:
        r""":math:`\hat X` (S, D, n_samples) of the fitted episodes."""
        return time_varying_activation(self.W, self.coefficients, self.onsets, n_samples)


def _normalize(W: FloatArray, C: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit Frobenius norm per synergy; scale moved into the coefficients."""
    n = np.sqrt(np.sum(W**2, axis=(1, 2)))
    n = np.where(n > 0.0, n, 1.0)
    return W / n[:, None, None], C * n[None, :]


def _initial_waveforms(X: FloatArray, shape: tuple[int, int, int], rng: np.random.Generator
                       ) -> FloatArray:
    """Initial synergies (K, D, L): random data windows plus 10 % uniform noise (all > 0)."""
    K, D, L = shape
    S, _, N = X.shape
    ep = rng.integers(0, S, K)
    start = rng.integers(0, N - L + 1, K)
    W0 = np.stack([X[e, :, t:t + L] for e, t in zip(ep, start, strict=True)])
    return np.asarray(W0 + 0.1 * (np.max(X) + 1e-300) * rng.uniform(0.0, 1.0, shape) + 1e-12)


def _inner_updates(X: FloatArray, W: FloatArray, onsets: IntArray, n_inner: int
                   ) -> tuple[FloatArray, FloatArray, float]:
    """Steps 2-3 at fixed onsets, ``n_inner`` times; returns (W, C, squared error)."""
    C = fit_coefficients(X, W, onsets)
    for _ in range(n_inner):
        W, C = _normalize(update_waveforms(X, W, C, onsets), C)
        C = fit_coefficients(X, W, onsets)
    return W, C, float(np.sum((X - activation_unchecked(W, C, onsets, X.shape[2])) ** 2))


def shift_synergy(W: FloatArray, onsets: IntArray, i: int, delta: int, N: int
                  ) -> tuple[FloatArray, IntArray]:
    r"""Move synergy ``i`` by ``delta`` samples inside its window, onsets compensating.

    :math:`W_i'(\tau) = W_i(\tau - \delta)`, :math:`t_{si}' = t_{si} - \delta` (clipped to the
    valid range), so :math:`W_i'(t - t_{si}') = W_i(t - t_{si})` where the content stays in the
    window. The vacated samples get 10 % of the synergy's mean (the multiplicative update cannot
    grow an exact zero); ``delta = 0`` returns copies of ``W`` and ``onsets`` unchanged. This is
    a move along the near-symmetry of the model: a synergy that is small near its window's
    edges is determined only up to such a shift, and the multiplicative update alone cannot
    slide a synergy that converged shifted.
    """
    L = W.shape[2]
    if delta == 0:
        return W.copy(), onsets.copy()
    Wn = W.copy()
    fill = 0.1 * float(np.mean(W[i])) + 1e-12
    Wn[i] = fill
    if delta > 0:
        Wn[i, :, delta:] = W[i, :, :L - delta]
    elif delta < 0:
        Wn[i, :, :L + delta] = W[i, :, -delta:]
    on = onsets.copy()
    on[:, i] = np.clip(onsets[:, i] - delta, -(L - 1), N - 1)
    return Wn, on


def _episode_errors(X: FloatArray, W: FloatArray, onsets: IntArray
                    ) -> tuple[FloatArray, FloatArray]:
    """Best scalings (S, K) for ``onsets`` and the squared error of each episode (S,)."""
    C = fit_coefficients(X, W, onsets)
    return C, np.sum((X - activation_unchecked(W, C, onsets, X.shape[2])) ** 2, axis=(1, 2))


def polish_onsets(X: FloatArray, W: FloatArray, onsets: IntArray,
                  previous: IntArray | None = None) -> IntArray:
    """Per-episode improvement of the matching-pursuit onsets (coordinate descent).

    Each episode keeps, of its greedy onsets and its ``previous`` ones, those with the smaller
    error (with the best scalings); then each synergy's onset is moved by -1 / +1 sample where
    that lowers the episode's error. Episodes are independent for fixed synergies, so every
    episode's error is non-increasing.
    """
    L, N = W.shape[2], X.shape[2]
    on = onsets.copy()
    _, err = _episode_errors(X, W, on)

    def keep_better(cand: IntArray) -> None:
        nonlocal err
        _, err_c = _episode_errors(X, W, cand)
        better = err_c < err
        on[better] = cand[better]
        err = np.where(better, err_c, err)

    if previous is not None:
        keep_better(previous)
    for i in range(W.shape[0]):
        for delta in (-1, 1):
            cand = on.copy()
            cand[:, i] = np.clip(on[:, i] + delta, -(L - 1), N - 1)
            keep_better(cand)
    return on


def _fit_once(X: FloatArray, W0: FloatArray, max_iter: int, tol: float, n_inner: int,
              max_shift: int) -> tuple[FloatArray, FloatArray, IntArray, float, int, bool]:
    """One run of the alternating algorithm from ``W0``; returns (W, C, onsets, sse, it, conv).

    When the error stalls, shifts of each synergy by up to ``max_shift`` samples
    (:func:`shift_synergy`) are tried; the best one that lowers the error is kept and the
    iteration goes on.
    """
    W = W0 / np.sqrt(np.sum(W0**2, axis=(1, 2)))[:, None, None]
    best: tuple[FloatArray, FloatArray, IntArray, float] | None = None
    stalled = 0
    onsets: IntArray | None = None
    for it in range(1, max_iter + 1):
        onsets = polish_onsets(X, W, find_onsets(X, W), onsets)
        W, C, sse = _inner_updates(X, W, onsets, n_inner)
        if best is None or sse < best[3]:
            improved = best is None or best[3] - sse > tol
            best = (W, C, onsets, sse)
            stalled = 0 if improved else stalled + 1
        else:  # the greedy onset search may make it worse: keep the best state
            stalled += 1
        if stalled >= _PATIENCE:
            moved = _best_shift(X, best, n_inner, tol, max_shift)
            if moved is None:
                return (*best, it, True)
            best, W, onsets, stalled = moved, moved[0], moved[2], 0
    if best is None:  # max_iter >= 1 is checked by the caller
        raise ConfigError("max_iter must be >= 1")
    return (*best, max_iter, False)


def _best_shift(X: FloatArray, state: tuple[FloatArray, FloatArray, IntArray, float],
                n_inner: int, tol: float, max_shift: int
                ) -> tuple[FloatArray, FloatArray, IntArray, float] | None:
    """The best improving :func:`shift_synergy` move from ``state``, or ``None``."""
    W, _, onsets, sse = state
    found: tuple[FloatArray, FloatArray, IntArray, float] | None = None
    for i in range(W.shape[0]):
        for delta in range(-max_shift, max_shift + 1):
            if delta == 0:
                continue
            Wc, oc = shift_synergy(W, onsets, i, delta, X.shape[2])
            Wc, Cc, sc = _inner_updates(X, Wc, oc, n_inner)
            if sc < sse - tol and (found is None or sc < found[3]):
                found = (Wc, Cc, oc, sc)
    return found


def fit_time_varying_synergies(
    X: ArrayLike,
    n_synergies: int,
    duration: int,
    seed: SeedLike = 0,
    n_init: int = 5,
    max_iter: int = 100,
    tol: float = 1e-5,
    n_inner: int = 10,
    max_shift: int = 2,
) -> TimeVaryingFit:
    """Fit ``K`` time-varying synergies of ``duration`` samples (d'Avella et al., 2003).

    Parameters
    ----------
    X : array_like, shape (S, D, N) or (D, N)
        Non-negative activations of ``S`` episodes (``D`` muscles, ``N`` samples each).
    n_synergies : int
        ``K >= 1``.
    duration : int
        Synergy length ``L`` [samples], ``1 <= L <= N``.
    seed : int or Generator
        Seed of the random initializations (data windows of random episodes and times, plus
        uniform noise of 10 % of the data's maximum).
    n_init : int
        Number of random initializations; the fit with the smallest error is kept.
    max_iter : int
        Iteration limit per initialization.
    tol : float
        Stop when :math:`R^2` has improved by less than ``tol`` in each of the last 3
        iterations (and no synergy shift improves it by more).
    n_inner : int
        Synergy and coefficient updates (steps 2-3) per onset search (step 1).
    max_shift : int
        Largest shift [samples] of a synergy inside its window tried when the error stalls
        (:func:`shift_synergy`; 0 disables these moves).

    Returns
    -------
    TimeVaryingFit

    Raises
    ------
    BoundsError
        Negative data.
    ShapeError, NonFiniteError, ConfigError
        Bad shapes, non-finite data or invalid settings.
    """
    Xa = check_array("X", X)
    if Xa.ndim == 2:
        Xa = Xa[None]
    if Xa.ndim != 3 or min(Xa.shape) < 1:
        raise ShapeError("X", (None, None, None), Xa.shape)
    if np.any(Xa < 0.0):
        raise BoundsError("time-varying synergies need non-negative data (muscle activations)")
    if not np.any(Xa > 0.0):
        raise ConfigError("X is all zero; there is nothing to decompose")
    N = Xa.shape[2]
    for name, value, hi in (("n_synergies", n_synergies, None), ("duration", duration, N),
                            ("n_init", n_init, None), ("max_iter", max_iter, None),
                            ("n_inner", n_inner, None)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1 or (
            hi is not None and value > hi
        ):
            limit = f"1..{hi}" if hi is not None else ">= 1"
            raise ConfigError(f"{name} must be an integer {limit}, got {value!r}")
    if isinstance(max_shift, bool) or not isinstance(max_shift, int | np.integer) or not (
        0 <= max_shift < duration
    ):
        raise ConfigError(f"max_shift must be an integer in 0..{duration - 1}, got {max_shift!r}")
    if not (np.isfinite(tol) and tol >= 0.0):
        raise ConfigError(f"tol must be a non-negative number, got {tol}")
    rng = make_rng(seed)
    # Fit at a power-of-two scale of the data (exact in floating point, so data of ordinary size
    # give the same bits): squared errors of data near 1e-200 would underflow to 0 otherwise.
    scale = float(2.0 ** np.floor(np.log2(np.max(Xa))))
    Xa = Xa / scale
    shape = (int(n_synergies), Xa.shape[1], int(duration))
    flat = np.moveaxis(Xa, 1, 0).reshape(Xa.shape[1], -1)
    sst = float(np.sum((flat - flat.mean(axis=1, keepdims=True)) ** 2))
    tol_sse = float(tol) * max(sst, 1e-300)  # an R^2 change of tol in squared error
    best = _fit_once(Xa, _initial_waveforms(Xa, shape, rng), int(max_iter), tol_sse,
                     int(n_inner), int(max_shift))
    for _ in range(int(n_init) - 1):
        run = _fit_once(Xa, _initial_waveforms(Xa, shape, rng), int(max_iter), tol_sse,
                        int(n_inner), int(max_shift))
        if run[3] < best[3]:
            best = run
    W, C, onsets, _, it, conv = best
    r2 = r_squared(Xa, time_varying_activation(W, C, onsets, N))
    return TimeVaryingFit(W, C * scale, onsets, r2, it, conv)
