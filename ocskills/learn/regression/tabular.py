"""Exact (tabular) regression: the weighted mean of the targets of each distinct input.

For data on a finite set of inputs (a finite MDP's state-action pairs) this is the exact
minimizer of ``sum_i u_i (y_i - f(z_i))^2`` over all functions ``f``; inputs never seen
predict ``default``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


@dataclass(frozen=True)
class TablePredictor:
    """Lookup table ``z -> f(z)``.

    Attributes
    ----------
    keys : ndarray, shape (M, d)
        Distinct inputs, sorted lexicographically.
    values : ndarray, shape (M,)
        Their fitted values.
    default : float
        Value of an input not in the table.
    """

    keys: FloatArray
    values: FloatArray
    default: float = 0.0

    def predict(self, inputs: FloatArray) -> FloatArray:
        """Table values at inputs (Q, d); returns (Q,)."""
        z = check_array("inputs", inputs, (None, self.keys.shape[1]))
        both = np.vstack([self.keys, z])
        _, inverse = np.unique(both, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        table = np.full(int(inverse.max()) + 1, self.default)
        table[inverse[: self.keys.shape[0]]] = self.values
        return table[inverse[self.keys.shape[0]:]]


@dataclass(frozen=True)
class TabularRegressor:
    """Exact regressor on a finite input set (see the module docstring).

    Parameters
    ----------
    default : float
        Prediction for inputs without data.
    """

    default: float = 0.0

    def fit(
        self, inputs: FloatArray, targets: FloatArray, sample_weight: FloatArray | None = None
    ) -> TablePredictor:
        """Weighted mean target per distinct input.

        Weights ``u_i >= 0``; a key whose weights sum to 0 gets ``default``.

        Raises
        ------
        ConfigError
            No samples, or a negative weight (the weighted least squares of the module
            docstring has no minimizer then).
        ShapeError
            Inputs not (N, d), targets or weights not (N,).
        """
        z = check_array("inputs", inputs, (None, None))
        y = check_array("targets", targets, (z.shape[0],))
        if z.shape[0] == 0:
            raise ConfigError("TabularRegressor needs at least one sample")
        u = np.ones_like(y) if sample_weight is None else check_array(
            "sample_weight", sample_weight, (z.shape[0],)
        )
        if np.any(u < 0):
            i = int(np.argmin(u))
            raise ConfigError(
                f"TabularRegressor's sample_weight must be >= 0, got {u[i]} at index {i}"
            )
        keys, inverse = np.unique(z, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        wsum = np.bincount(inverse, weights=u, minlength=keys.shape[0])
        ysum = np.bincount(inverse, weights=u * y, minlength=keys.shape[0])
        values = np.where(wsum > 0, ysum / np.where(wsum > 0, wsum, 1.0), self.default)
        return TablePredictor(keys, values, self.default)
