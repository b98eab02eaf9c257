"""Regressors of the value-based learners: tables, extra-trees, MLP, LWR metric and weights."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.ensemble import ExtraTreesRegressor

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression import (
    ExtraTreesRegression,
    LwrRegression,
    MlpRegression,
    Regressor,
    TabularRegressor,
)
from ocskills.learn.regression.lwr import build_index, kernel_weights, lwr_predict, metric_bandwidth


def test_tabular_weighted_mean_per_input() -> None:
    z = np.array([[0.0], [1.0], [0.0], [1.0]])
    f = TabularRegressor(default=-7.0).fit(z, np.array([1.0, 2.0, 3.0, 6.0]),
                                           np.array([1.0, 1.0, 3.0, 1.0]))
    np.testing.assert_allclose(f.predict(np.array([[1.0], [0.0], [0.5]])),
                               [4.0, 2.5, -7.0], rtol=1e-15)


def test_metric_bandwidth_reproduces_the_thesis_kernel() -> None:
    D = np.array([30.0, 3.0, 2.0])
    dz = np.random.default_rng(0).standard_normal((5, 3)) * 0.2
    h = metric_bandwidth(np.diag(D))
    np.testing.assert_allclose(kernel_weights(np.sum((dz / h) ** 2, axis=1)),
                               np.exp(-np.sum(dz**2 * D, axis=1)), rtol=1e-14)
    with pytest.raises(ConfigError, match="positive definite"):
        metric_bandwidth([1.0, 0.0])
    with pytest.raises(ConfigError, match="diagonal"):
        metric_bandwidth([[1.0, 0.1], [0.1, 1.0]])
    with pytest.raises(ShapeError, match=r"metric D must have shape \(3,\), got shape \(2,\)"):
        metric_bandwidth([1.0, 1.0], d=3)


def test_unit_sample_weights_change_nothing() -> None:
    rng = np.random.default_rng(3)
    z, y = rng.uniform(-1, 1, (300, 2)), rng.standard_normal((300, 1))
    q = rng.uniform(-1, 1, (20, 2))
    plain = lwr_predict(build_index(z, y, 0.3), q).value
    ones = lwr_predict(build_index(z, y, 0.3, np.ones(300)), q).value
    # the weighted global prior equals the plain one up to round-off
    np.testing.assert_allclose(ones, plain, rtol=0, atol=1e-12)
    with pytest.raises(ConfigError, match="sample_weights"):
        build_index(z, y, 0.3, -np.ones(300))


def test_zero_weight_samples_are_ignored() -> None:
    rng = np.random.default_rng(4)
    z = rng.uniform(-1, 1, (200, 1))
    y = 2.0 * z[:, 0] + 1.0
    y_bad = y.copy()
    y_bad[100:] = 50.0
    u = np.r_[np.ones(100), np.zeros(100)]
    f = LwrRegression([4.0]).fit(z, y_bad, u)
    # data of a linear function: reproduced exactly (round-off) from the weighted half
    np.testing.assert_allclose(f.predict(np.array([[0.3]])), [1.6], atol=1e-9)


@pytest.mark.parametrize(
    "model", [ExtraTreesRegression(seed=0), MlpRegression(max_iter=200, seed=0)]
)
def test_sklearn_regressors_fit_a_smooth_function(model: Regressor) -> None:
    rng = np.random.default_rng(5)
    z = rng.uniform(-1, 1, (400, 2))
    y = np.sin(2 * z[:, 0]) + z[:, 1] ** 2 + 100.0  # offset: targets are standardized
    f = model.fit(z, y)
    zt = rng.uniform(-0.9, 0.9, (200, 2))
    err = f.predict(zt) - (np.sin(2 * zt[:, 0]) + zt[:, 1] ** 2 + 100.0)
    # seed 5: 400 noise-free samples; RMS error below 5 % of the function's range (~2.8)
    assert np.sqrt(np.mean(err**2)) < 0.14


def test_extra_trees_settings_and_errors() -> None:
    z, y = np.zeros((5, 3)), np.zeros(5)
    trees = ExtraTreesRegression().fit(z, y).model
    assert isinstance(trees, ExtraTreesRegressor)
    assert (trees.n_estimators, trees.max_features, trees.min_samples_split) == (20, 3, 2)
    with pytest.raises(ConfigError, match="max_features"):
        ExtraTreesRegression(max_features=4).fit(z, y)
    with pytest.raises(ConfigError, match="at least one"):
        ExtraTreesRegression().fit(np.zeros((0, 3)), np.zeros(0))
