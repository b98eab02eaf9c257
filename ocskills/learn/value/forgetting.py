r"""Local forgetting (ch. 4.4): old samples of oversampled regions leave the data set.

Sample ``i`` (in the order of the history, oldest first) is removed when at least
``max_newer`` *newer* samples lie within ``radius`` of it in the scaled state-action space
``z / h`` (``h`` the bandwidth of the Q-kernel ``diag(D, D_A)``, so ``radius = 1`` is the
distance at which the kernel weight is ``exp(-1/2)``). The count looks at the
``4 max_newer + 1`` nearest samples (a KD-tree query of all samples at once), so it never
exceeds the true count: a sample is only removed from a region that holds at least
``max_newer`` newer ones.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import BoolArray, FloatArray


def keep_mask(scaled_inputs: FloatArray, max_newer: int, radius: float) -> BoolArray:
    """Mask (N,) of the samples to keep (module docstring).

    Parameters
    ----------
    scaled_inputs : ndarray, shape (N, d)
        Scaled state-action inputs, oldest first.
    max_newer : int
        Number of newer samples within ``radius`` that makes a sample obsolete (``>= 1``).
    radius : float
        Neighbourhood radius in scaled units (``> 0``).
    """
    if max_newer < 1 or not (np.isfinite(radius) and radius > 0):
        raise ConfigError(f"forgetting needs max_newer >= 1 and radius > 0, got "
                          f"{max_newer}, {radius}")
    n = scaled_inputs.shape[0]
    if n <= max_newer:
        return np.ones(n, dtype=bool)
    k = min(n, 4 * max_newer + 1)
    _, idx = cKDTree(scaled_inputs).query(scaled_inputs, k=k, distance_upper_bound=radius)
    idx = np.asarray(idx).reshape(n, k)
    newer = (idx < n) & (idx > np.arange(n)[:, None])
    return np.asarray(newer.sum(axis=1) < max_newer)
