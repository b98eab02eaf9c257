"""Extra-trees regression (Geurts, Ernst & Wehenkel 2006; tree-based FQI, Ernst et al. 2005).

A thin wrapper of scikit-learn's ``ExtraTreesRegressor`` with the FQI names of ch. 4.5:
``M`` trees (``n_estimators``), ``K`` candidate inputs per split (``max_features``; default all
inputs, ``K = d``) and ``n_min`` samples needed to split a node (``min_samples_split``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from sklearn.ensemble import ExtraTreesRegressor

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array, check_weights
from ocskills.core.types import FloatArray


class Estimator(Protocol):
    """A fitted scikit-learn regressor."""

    def predict(self, X: FloatArray) -> FloatArray:
        """Predictions (Q,) at inputs (Q, d)."""
        ...


@dataclass(frozen=True)
class SklearnPredictor:
    """A fitted scikit-learn regressor with input and target standardization undone.

    Attributes
    ----------
    model : object
        Fitted estimator with ``predict``.
    input_mean, input_scale : ndarray, shape (d,)
        ``z_std = (z - mean) / scale`` is what the model saw.
    target_mean, target_scale : float
        ``y = mean + scale * model(z_std)``.
    """

    model: Estimator
    input_mean: FloatArray
    input_scale: FloatArray
    target_mean: float = 0.0
    target_scale: float = 1.0

    def predict(self, inputs: FloatArray) -> FloatArray:
        """Predictions at inputs (Q, d); returns (Q,)."""
        z = check_array("inputs", inputs, (None, self.input_mean.shape[0]))
        if z.shape[0] == 0:
            return np.zeros(0)
        out = self.model.predict((z - self.input_mean) / self.input_scale)
        return self.target_mean + self.target_scale * np.asarray(out, dtype=np.float64)


def check_training_data(
    inputs: FloatArray, targets: FloatArray, sample_weight: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Validate inputs (N, d), targets (N,) and optional weights (N,) >= 0; ``N >= 1``."""
    z = check_array("inputs", inputs, (None, None))
    y = check_array("targets", targets, (z.shape[0],))
    if z.shape[0] == 0:
        raise ConfigError("regression needs at least one sample")
    if sample_weight is None:
        return z, y, None
    u = check_weights("sample_weight", sample_weight, z.shape[0])
    return z, y, u


@dataclass(frozen=True)
class ExtraTreesRegression:
    """Extra-trees regressor of CE-Tree (ch. 4.5: ``M = 20``, ``K`` = all inputs, ``n_min = 2``).

    Parameters
    ----------
    n_trees : int
        ``M``.
    max_features : int, optional
        ``K`` (default: the number of inputs, state plus action variables).
    min_samples_split : int
        ``n_min``.
    seed : int
        Seed of the tree randomization.
    n_jobs : int, optional
        Parallel jobs of scikit-learn (default 1).
    """

    n_trees: int = 20
    max_features: int | None = None
    min_samples_split: int = 2
    seed: int = 0
    n_jobs: int | None = 1

    def fit(
        self, inputs: FloatArray, targets: FloatArray, sample_weight: FloatArray | None = None
    ) -> SklearnPredictor:
        """Fit the ensemble (inputs are used unscaled: trees are scale invariant)."""
        z, y, u = check_training_data(inputs, targets, sample_weight)
        if self.n_trees < 1 or self.min_samples_split < 2:
            raise ConfigError("extra-trees need n_trees >= 1 and min_samples_split >= 2")
        k = z.shape[1] if self.max_features is None else int(self.max_features)
        if not 1 <= k <= z.shape[1]:
            raise ConfigError(f"max_features K must lie in [1, {z.shape[1]}], got {k}")
        model = ExtraTreesRegressor(
            n_estimators=self.n_trees,
            max_features=k,
            min_samples_split=self.min_samples_split,
            random_state=self.seed,
            n_jobs=self.n_jobs,
        )
        model.fit(z, y, sample_weight=u)
        d = z.shape[1]
        return SklearnPredictor(model, np.zeros(d), np.ones(d))
