r"""Gaussian kernels of the LWR regressors: bandwidths, the thesis' metric form, cut-off radius.

The kernel on scaled inputs ``s = z / h`` is ``w = exp(-1/2 |s_i - s_q|^2)``, i.e. the metric
``D = diag(1 / h^2)`` with a factor 1/2; the thesis writes ``exp(-dz^T D dz)`` (ch. 4.4), which
:func:`metric_bandwidth` converts (``h = 1 / sqrt(2 D_ii)``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


def check_bandwidth(bandwidth: ArrayLike, d: int) -> FloatArray:
    """Return the bandwidth as a positive finite vector of shape (d,).

    Raises
    ------
    ConfigError
        If an entry is not positive or not finite.
    ShapeError
        If it is neither a scalar nor of shape (d,).
    """
    h = np.asarray(bandwidth, dtype=np.float64)
    if h.ndim == 0:
        h = np.full(d, float(h))
    if h.shape != (d,):
        raise ShapeError("bandwidth", (d,), h.shape)
    if not np.all(np.isfinite(h) & (h > 0)):
        raise ConfigError(f"bandwidth entries must be positive and finite, got {h.tolist()}")
    return h


def metric_bandwidth(metric: ArrayLike, d: int | None = None) -> FloatArray:
    r"""Bandwidth ``h`` of the kernel ``exp(-dz^T D dz)`` written with a metric ``D``.

    ``exp(-dz^T D dz) = exp(-1/2 |dz / h|^2)`` for ``h = 1 / sqrt(2 D_ii)`` (the thesis'
    kernels, ch. 4.4, have no factor 1/2).

    Parameters
    ----------
    metric : array_like, shape (d,) or (d, d)
        Diagonal of ``D`` or ``D`` itself (diagonal, positive definite) [1 / input unit^2].
    d : int, optional
        Expected input dimension.

    Returns
    -------
    ndarray, shape (d,)
        Bandwidth in input units.

    Raises
    ------
    ConfigError
        ``D`` is not diagonal, or not positive definite (an entry <= 0 or not finite).
    ShapeError
        ``D`` has the wrong shape.
    """
    D = np.asarray(metric, dtype=np.float64)
    if D.ndim == 2:
        if D.shape[0] != D.shape[1]:
            raise ShapeError("metric D", (D.shape[0], D.shape[0]), D.shape)
        if np.any(D != np.diag(np.diag(D))):
            raise ConfigError("kernel metric D must be diagonal; pass its diagonal or diag(...)")
        D = np.diag(D).copy()
    if D.ndim != 1 or (d is not None and D.shape != (d,)):
        raise ShapeError("metric D", (d,), D.shape)
    if not np.all(np.isfinite(D) & (D > 0)):
        raise ConfigError(
            f"kernel metric D must be positive definite (all diagonal entries > 0 and finite), "
            f"got diagonal {D.tolist()}"
        )
    return np.asarray(1.0 / np.sqrt(2.0 * D))


def cutoff_radius(weight_cutoff: float) -> float:
    """Scaled radius ``r_c = sqrt(-2 ln w_min)``; beyond it kernel weights are below ``w_min``."""
    if not (0.0 < weight_cutoff < 1.0):
        raise ConfigError(f"weight_cutoff must lie in (0, 1), got {weight_cutoff}")
    return float(np.sqrt(-2.0 * np.log(weight_cutoff)))


def suggest_bandwidth(inputs: ArrayLike, fraction: float = 0.2) -> FloatArray:
    """A starting bandwidth: ``fraction`` times the per-dimension standard deviation of the data.

    Parameters
    ----------
    inputs : array_like, shape (N, d)
    fraction : float
        Fraction of the standard deviation; dimensions without spread get bandwidth 1.

    Returns
    -------
    ndarray, shape (d,)
    """
    z = check_array("inputs", inputs, (None, None))
    if z.shape[0] == 0 or not fraction > 0:
        raise ConfigError("suggest_bandwidth needs at least one sample and fraction > 0")
    std = z.std(axis=0)
    return np.where(std > 0, fraction * std, 1.0)


def kernel_weights(sq_dist: FloatArray) -> FloatArray:
    r"""Gaussian kernel ``w = exp(-d^2 / 2)`` of squared scaled distances (inf -> 0)."""
    return np.exp(-0.5 * sq_dist)
