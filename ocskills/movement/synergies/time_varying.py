r"""Time-varying muscle synergies, ch. 5.2.4 (d'Avella et al., 2003; d'Avella and Bizzi, 2005).

Each synergy :math:`W_i` is a non-negative spatio-temporal waveform (``D`` muscles x ``L``
samples). An episode ``s`` of activations is a sum of scaled, time-shifted synergies

.. math:: \mathbf a_s(t) = \sum_{i=1}^{K} c_{si}\, W_i(t - t_{si}),
          \qquad W_i(\tau) = 0 \text{ for } \tau \notin [0, L),

with scaling coefficients :math:`c_{si} \ge 0` and onset times :math:`t_{si}` (integer samples)
per episode, and synergies shared by all episodes (each synergy occurs once per episode, as in
d'Avella et al. 2003). Onsets range over :math:`-(L-1) \le t_{si} \le N-1`: a synergy may be cut
by the start or the end of the episode.

This module holds the model (:func:`time_varying_activation`, :func:`r_squared`) and the three
steps of the alternating fit of d'Avella et al. (2003) for episodes ``X`` (S, D, N); the loop is
:func:`ocskills.movement.synergies.time_varying_fit.fit_time_varying_synergies`.

1. onsets, per episode by matching pursuit (:func:`find_onsets`): the scalar product of the
   residual with every synergy at every shift,
   :math:`\phi_i(t) = \sum_\tau \operatorname{tr}(R(t + \tau)^T W_i(\tau))`
   (a cross-correlation, computed by FFT: :func:`cross_correlation`), picks the best synergy and
   shift; the synergy is scaled by :math:`\max(\phi, 0) / \|W_i\|^2`, subtracted, and the search
   repeats over the remaining synergies;
2. coefficients for those onsets by non-negative least squares (:func:`fit_coefficients`,
   ``scipy.optimize.nnls``);
3. synergies by the multiplicative (NMF-style) update (:func:`update_waveforms`), which keeps them
   non-negative,

   .. math:: W_i(\tau) \leftarrow W_i(\tau) \odot
             \frac{\sum_s c_{si} X_s(t_{si} + \tau)}{\sum_s c_{si} \hat X_s(t_{si} + \tau)}.

The quality measure is the (per-muscle centered) :math:`R^2` of d'Avella et al. (2003).

Units: time in samples; activations dimensionless (or the data's units).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import nnls

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.core.types import IntArray
from ocskills.movement.synergies.muscle import vaf


def _check_waveforms(W: ArrayLike) -> FloatArray:
    """Non-negative synergies (K, D, L)."""
    Wa = check_array("W", W, ndim=3)
    if min(Wa.shape) < 1:
        raise ShapeError("W", (None, None, None), Wa.shape)
    if np.any(Wa < 0.0):
        raise BoundsError("time-varying synergies W must be non-negative")
    return Wa


def _check_n_samples(n_samples: int) -> int:
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 1:
        raise ConfigError(f"n_samples must be a positive integer, got {n_samples!r}")
    return int(n_samples)


def time_varying_activation(
    W: ArrayLike, coefficients: ArrayLike, onsets: ArrayLike, n_samples: int
) -> FloatArray:
    r"""Activations :math:`a_s(t) = \sum_i c_{si} W_i(t - t_{si})`, ``t = 0 .. n_samples - 1``.

    Parameters
    ----------
    W : array_like, shape (K, D, L)
        Synergies (non-negative).
    coefficients : array_like, shape (K,) or (S, K)
        Scalings of one episode or of ``S`` episodes (non-negative).
    onsets : array_like of int, same shape as ``coefficients``
        Onsets [samples] in ``-(L-1) .. n_samples - 1``.
    n_samples : int
        Episode length ``N``.

    Returns
    -------
    ndarray, shape (D, N) or (S, D, N)

    Raises
    ------
    ShapeError, NonFiniteError, BoundsError, ConfigError
        Bad shapes, non-finite, negative or out-of-range entries.
    """
    Wa = _check_waveforms(W)
    K, D, L = Wa.shape
    N = _check_n_samples(n_samples)
    c = check_array("coefficients", coefficients)
    single = c.ndim == 1
    c2 = check_array("coefficients", c.reshape(1, -1) if single else c, (None, K))
    if np.any(c2 < 0.0):
        raise BoundsError("synergy coefficients must be non-negative")
    on_raw = check_array("onsets", onsets, c.shape)
    on = _check_onsets(on_raw.reshape(c2.shape), L, N)
    X = activation_unchecked(Wa, c2, on, N)
    return X[0] if single else X


def activation_unchecked(W: FloatArray, C: FloatArray, onsets: IntArray, N: int) -> FloatArray:
    """:func:`time_varying_activation` unchecked: ``W`` (K, D, L), ``C``, ``onsets`` (S, K)."""
    K, D, L = W.shape
    S = C.shape[0]
    pad = L - 1
    out = np.zeros((S, N + 2 * pad, D))  # time-major, padded by L - 1 on both sides
    rows = np.arange(S)[:, None]
    window = np.arange(L)[None, :]
    for i in range(K):  # one occurrence of synergy i per episode: no repeated indices
        out[rows, onsets[:, i, None] + pad + window] += C[:, i, None, None] * W[i].T[None]
    return np.ascontiguousarray(out[:, pad:pad + N].transpose(0, 2, 1))


def _check_onsets(raw: FloatArray, L: int, N: int) -> IntArray:
    """Integer onsets in ``-(L-1) .. N-1``."""
    on = np.rint(raw).astype(np.int64)
    if np.any(on != raw):
        raise ConfigError("onsets must be integers (sample indices)")
    if np.any(on < -(L - 1)) or np.any(on > N - 1):
        raise BoundsError(f"onsets must lie in {-(L - 1)} .. {N - 1} (overlap the episode)")
    return on


def r_squared(X: ArrayLike, X_hat: ArrayLike) -> float:
    r""":math:`R^2 = 1 - \mathrm{SSE}/\mathrm{SST}`, SST about each muscle's mean (d'Avella 2003).

    ``X``, ``X_hat`` (..., D, N); the mean of muscle ``d`` is taken over all episodes and samples
    (the centered :func:`~ocskills.movement.synergies.muscle.vaf` of the muscles' rows).
    """
    Xa = check_array("X", X)
    Xh = check_array("X_hat", X_hat, Xa.shape)
    if Xa.ndim < 2:
        raise ShapeError("X", (None, None), Xa.shape)
    rows = Xa.shape[-2]
    return vaf(np.moveaxis(Xa, -2, 0).reshape(rows, -1), np.moveaxis(Xh, -2, 0).reshape(rows, -1),
               centered=True)


def cross_correlation(R: FloatArray, W: FloatArray) -> FloatArray:
    r""":math:`\phi_{si}(t) = \sum_{\tau, d} R_{s,d}(t + \tau) W_{i,d}(\tau)` for all onsets.

    ``R`` (S, D, N), ``W`` (K, D, L) -> (S, K, N + L - 1); index ``j`` is onset ``j - (L - 1)``.
    """
    from scipy.signal import fftconvolve  # lazily: scipy.signal costs seconds to import

    L = W.shape[2]
    full = fftconvolve(R[:, None], W[None, :, :, ::-1], mode="full", axes=-1)
    phi = full.sum(axis=2)
    return np.asarray(phi[..., : R.shape[2] + L - 1])


def find_onsets(X: FloatArray, W: FloatArray) -> IntArray:
    """Onsets (S, K) [samples] by matching pursuit on the residual (step 1 of the algorithm).

    ``X`` (S, D, N) and ``W`` (K, D, L) are not validated (an inner step of the fit). Each
    synergy is placed once per episode, the best-matching (synergy, shift) first.
    """
    S, _, N = X.shape
    K, _, L = W.shape
    sq = np.sum(W**2, axis=(1, 2))
    sq = np.where(sq > 0.0, sq, 1.0)
    R = X.copy()
    onsets = np.zeros((S, K), dtype=np.int64)
    free = np.ones((S, K), dtype=bool)
    rows = np.arange(S)
    for _ in range(K):
        phi = cross_correlation(R, W)
        phi = np.where(free[:, :, None], phi, -np.inf)
        best = np.argmax(phi.reshape(S, -1), axis=1)
        i, j = np.divmod(best, phi.shape[2])
        onsets[rows, i] = j - (L - 1)
        free[rows, i] = False
        scale = np.maximum(phi[rows, i, j], 0.0) / sq[i]
        one = np.zeros((S, K))
        one[rows, i] = scale
        R -= activation_unchecked(W, one, onsets, N)
    return onsets


def fit_coefficients(X: FloatArray, W: FloatArray, onsets: IntArray) -> FloatArray:
    r"""Scalings (S, K): :math:`\min_{c_s \ge 0} \|X_s - \sum_i c_{si} W_i(t - t_{si})\|^2`.

    Step 2 of the algorithm; ``X`` (S, D, N), ``W`` (K, D, L), ``onsets`` (S, K) are not
    validated. With the shifted synergies ``B`` (K, D N) of an episode, the Gram matrix
    :math:`G = B B^T` and :math:`b = B x`, the unconstrained optimum :math:`G^{-1} b` is the
    answer when it is non-negative; otherwise the equivalent ``K x K`` problem
    :math:`\min_{c \ge 0} \|L^T c - L^{-1} b\|^2` (:math:`G = L L^T`) goes to
    ``scipy.optimize.nnls``.
    """
    S, D, N = X.shape
    K = W.shape[0]
    eye = np.tile(np.eye(K), (S, 1))  # episode s, synergy k -> row s K + k
    basis = activation_unchecked(W, eye, np.repeat(onsets, K, axis=0), N).reshape(S, K, D * N)
    G = np.einsum("skn,sjn->skj", basis, basis)
    b = np.einsum("skn,sn->sk", basis, X.reshape(S, D * N))
    ridge = 1e-12 * np.maximum(np.trace(G, axis1=1, axis2=2), 1e-300)[:, None, None]
    G = G + ridge * np.eye(K)
    # the unconstrained optimum is the NNLS solution whenever it is non-negative (most episodes)
    C = np.linalg.solve(G, b[:, :, None])[:, :, 0]
    negative = np.flatnonzero(np.any(C < 0.0, axis=1))
    if negative.size:
        Lc = np.linalg.cholesky(G[negative])
        rhs = np.linalg.solve(Lc, b[negative, :, None])[:, :, 0]
        for j, s in enumerate(negative):
            C[s] = nnls(Lc[j].T, rhs[j])[0]
    return C


def _windows(X: FloatArray, onsets: IntArray, L: int) -> FloatArray:
    """``X_s(t_si + tau)`` for tau = 0 .. L-1, zero outside the episode: (S, K, D, L)."""
    S, D, N = X.shape
    Xp = np.zeros((S, D, N + 2 * (L - 1)))
    Xp[:, :, L - 1:L - 1 + N] = X
    idx = onsets[:, :, None] + (L - 1) + np.arange(L)[None, None]  # (S, K, L)
    return np.take_along_axis(Xp[:, None], idx[:, :, None, :], axis=3)


def update_waveforms(X: FloatArray, W: FloatArray, C: FloatArray, onsets: IntArray,
                     eps: float = 1e-12) -> FloatArray:
    """Multiplicative update of the synergies (step 3 of the algorithm), returns (K, D, L).

    ``X`` (S, D, N), ``W`` (K, D, L), ``C`` and ``onsets`` (S, K), not validated. Entries whose
    denominator is below ``eps`` (no data under them) are left unchanged. For fixed ``C`` and
    onsets the model is linear in ``W`` with a non-negative design, so this is the Lee-Seung
    update and the squared error does not increase.
    """
    L = W.shape[2]
    X_hat = activation_unchecked(W, C, onsets, X.shape[2])
    num = np.einsum("sk,skdl->kdl", C, _windows(X, onsets, L))
    den = np.einsum("sk,skdl->kdl", C, _windows(X_hat, onsets, L))
    ratio = np.where(den > eps, num / np.maximum(den, eps), 1.0)
    return np.asarray(W * ratio)

