r"""Time-varying synergies as a parametrized open-loop movement primitive (ch. 5.2.4).

With the synergies :math:`W_i` fixed (e.g. fitted from data by
:func:`~ocskills.movement.synergies.time_varying_fit.fit_time_varying_synergies`), the primitive's
parameters are the scaling and the shift of each synergy, as in the thesis,

.. math:: \mathbf a(t) = \sum_{i=1}^{K} c_i\, W_i(t - \tau_i), \qquad
          \mathbf w = [c_1, \dots, c_K, \tau_1, \dots, \tau_K],

with :math:`c_i \in [0, c_{max}]` and :math:`\tau_i \in [-(L-1), N-1]` [samples]. For a
continuous parameter search the shifts may be fractional: :math:`W_i` is linearly interpolated
between its samples (and between its ends and zero), which equals
:func:`~ocskills.movement.synergies.time_varying.time_varying_activation` for integer shifts.

The activations are the controls directly (one synergy sample per control step); as the thesis
notes, there is no feedback: :meth:`SynergyPrimitive.act` ignores the state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array, check_in_bounds


def shifted_waveforms(W: FloatArray, shifts: FloatArray, n_samples: int) -> FloatArray:
    r""":math:`W_i(t - \tau_i)` for ``t = 0 .. n_samples - 1``, linear interpolation in ``t``.

    Parameters
    ----------
    W : ndarray, shape (K, D, L)
        Synergies.
    shifts : ndarray, shape (K,)
        Onsets :math:`\tau_i` [samples], may be fractional.
    n_samples : int
        ``N``.

    Returns
    -------
    ndarray, shape (K, N, D)
        :math:`W_i` extended by zeros at :math:`\tau = -1` and :math:`\tau = L` and
        interpolated linearly, so the result is continuous (piecewise linear) in the shifts and
        zero where :math:`t - \tau_i \notin (-1, L)`.
    """
    K, D, L = W.shape
    zero = np.zeros((K, D, 1))
    Wp = np.concatenate([zero, W, zero], axis=2)  # index j is tau = j - 1, tau in [-1, L]
    tau = np.arange(n_samples)[None, :] - shifts[:, None]  # (K, N)
    inside = (tau > -1.0) & (tau < L)
    lo = np.clip(np.floor(tau), -1, L - 1).astype(np.int64)  # lower neighbour, -1 .. L-1
    frac = np.where(inside, tau - lo, 0.0)
    rows = np.arange(K)[:, None]
    lower = Wp[rows, :, lo + 1]  # (K, N, D)
    upper = Wp[rows, :, lo + 2]
    values = (1.0 - frac)[..., None] * lower + frac[..., None] * upper
    return np.where(inside[..., None], values, 0.0)


@dataclass(frozen=True)
class SynergyPrimitive:
    r"""Scaled, shifted time-varying synergies with a bounded parameter vector (ch. 5.2.4).

    Parameters
    ----------
    W : array_like, shape (K, D, L)
        Fixed non-negative synergies (``D`` activations, ``L`` samples).
    coefficients : array_like, shape (K,)
        Scalings :math:`c_i \ge 0`.
    shifts : array_like, shape (K,)
        Onsets :math:`\tau_i` [samples] (fractional allowed).
    n_samples : int
        Episode length ``N`` [samples = control steps].
    coefficient_upper : float
        Upper bound :math:`c_{max}` of every scaling (default 10).
    """

    W: FloatArray
    coefficients: FloatArray
    shifts: FloatArray
    n_samples: int
    coefficient_upper: float = 10.0
    _activation: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        Wa = check_array("W", self.W, ndim=3)
        if min(Wa.shape) < 1:
            raise ShapeError("W", (None, None, None), Wa.shape)
        if np.any(Wa < 0.0):
            raise BoundsError("time-varying synergies W must be non-negative")
        n = self.n_samples
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ConfigError(f"n_samples must be a positive integer, got {n!r}")
        if not (np.isfinite(self.coefficient_upper) and self.coefficient_upper > 0.0):
            raise BoundsError(
                f"coefficient_upper must be a finite positive bound, got {self.coefficient_upper}"
            )
        object.__setattr__(self, "W", Wa)
        object.__setattr__(self, "n_samples", int(n))
        K = Wa.shape[0]
        c = check_array("coefficients", self.coefficients, (K,))
        s = check_array("shifts", self.shifts, (K,))
        lo, hi = self.bounds
        check_in_bounds("synergy primitive parameters", np.concatenate([c, s]), lo, hi)
        object.__setattr__(self, "coefficients", c)
        object.__setattr__(self, "shifts", s)
        act = np.einsum("k,knd->nd", c, shifted_waveforms(Wa, s, int(n)))
        object.__setattr__(self, "_activation", act)

    @property
    def n_synergies(self) -> int:
        """``K``."""
        return int(self.W.shape[0])

    @property
    def n_params(self) -> int:
        """``2 K``."""
        return 2 * self.n_synergies

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """``([0]*K + [-(L-1)]*K, [c_max]*K + [N-1]*K)``, each (2 K,)."""
        K, _, L = self.W.shape
        lower = np.concatenate([np.zeros(K), np.full(K, -(L - 1.0))])
        upper = np.concatenate([np.full(K, float(self.coefficient_upper)),
                                np.full(K, self.n_samples - 1.0)])
        return lower, upper

    def to_vector(self) -> FloatArray:
        """``w = [c_1..c_K, tau_1..tau_K]`` (2 K,)."""
        return np.concatenate([self.coefficients, self.shifts])

    def from_vector(self, w: ArrayLike) -> SynergyPrimitive:
        """A copy with parameters ``w`` (2 K,).

        Raises
        ------
        ShapeError, NonFiniteError
            Wrong length or non-finite entries.
        BoundsError
            An entry outside :attr:`bounds`.
        """
        lo, hi = self.bounds
        wv = check_in_bounds("synergy primitive parameters",
                             check_array("w", w, (self.n_params,)), lo, hi)
        K = self.n_synergies
        return SynergyPrimitive(self.W, wv[:K], wv[K:], self.n_samples, self.coefficient_upper)

    def activation(self) -> FloatArray:
        """The activations :math:`a(t)`, ``t = 0 .. N - 1``, shape (N, D) (time-major)."""
        return self._activation.copy()

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Open-loop control :math:`a(t)` (D,) at step ``t`` (zero past the episode)."""
        if isinstance(t, bool) or not isinstance(t, int | np.integer) or t < 0:
            raise ConfigError(f"time step must be a non-negative integer, got {t!r}")
        if t >= self.n_samples:
            return np.zeros(self.W.shape[1])
        return self._activation[int(t)].copy()
