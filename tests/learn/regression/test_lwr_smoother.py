"""The fixed-design LWR smoother equals the LWR prediction for any targets."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression.lwr import (
    build_index,
    lwr_predict_on,
    neighbour_weights,
    with_targets,
)
from ocskills.learn.regression.lwr_smoother import build_design, build_smoother, refit, smooth


@pytest.mark.parametrize("weighted", [False, True])
def test_smoother_matches_lwr_for_new_targets(weighted: bool) -> None:
    rng = np.random.default_rng(7)
    z = rng.uniform(-1, 1, (400, 3))
    q = rng.uniform(-1.2, 1.2, (60, 3))
    u = rng.uniform(0.2, 3.0, 400) if weighted else None
    h = np.array([0.3, 0.4, 0.5])
    index = build_index(z, np.zeros((400, 1)), h, u)
    idx, w = neighbour_weights(index, q / h, k=40)
    sm = build_smoother(index, z, q, idx, w, 1e-3)
    for seed in range(3):  # the same smoother serves every target vector
        y = np.random.default_rng(seed).standard_normal(400)
        ref_index = build_index(z, y[:, None], h, u)
        ref = lwr_predict_on(ref_index, q, idx, w, 1e-3).value[:, 0]
        # two orders of the same linear algebra: round-off of O(1) predictions
        np.testing.assert_allclose(smooth(sm, y), ref, rtol=0, atol=1e-10)


@pytest.mark.parametrize("d", [1, 2, 4])
def test_refit_equals_lwr_for_new_targets_and_weights(d: int) -> None:
    """The kept design rows give lwr_predict_on's arithmetic exactly, compiled to round-off."""
    rng = np.random.default_rng(11)  # seed 11; d = 4 exercises the Cholesky beyond 3 x 3
    z = rng.uniform(-1, 1, (300, d))
    q = rng.uniform(-1.2, 1.2, (50, d))
    h = np.linspace(0.3, 0.8, d)
    index = build_index(z, np.zeros((300, 1)), h)
    idx, w = neighbour_weights(index, q / h, k=30)
    design = build_design(index, z, q, idx, w)
    for seed in range(3):  # one design, new targets and weights each time
        g = np.random.default_rng(seed)
        y, u = g.standard_normal(300), g.uniform(0.0, 4.0, 300)
        ref = lwr_predict_on(with_targets(index, z, y[:, None], u), q, idx, w, 1e-3).value[:, 0]
        np.testing.assert_array_equal(refit(design, y, u, 1e-3, compiled=False), ref)
        # the compiled kernel sums in another order: round-off of O(1) predictions
        np.testing.assert_allclose(refit(design, y, u, 1e-3), ref, rtol=0, atol=1e-12)
        # the weights matter: equal weights give another fit
        assert np.max(np.abs(refit(design, y, np.ones(300), 1e-3) - ref)) > 1e-3


def test_refit_rejects_bad_weights_and_shapes() -> None:
    z = np.random.default_rng(0).uniform(-1, 1, (20, 2))
    index = build_index(z, np.zeros((20, 1)), 0.5)
    design = build_design(index, z, z, *neighbour_weights(index, z / 0.5, k=5))
    with pytest.raises(ConfigError, match="sample_weights must be >= 0 with a positive sum"):
        refit(design, np.zeros(20), np.zeros(20), 1e-3)
    with pytest.raises(ConfigError, match="sample_weights must be >= 0"):
        refit(design, np.zeros(20), -np.ones(20), 1e-3)
    with pytest.raises(ShapeError, match="targets"):
        refit(design, np.zeros(19), np.ones(20), 1e-3)
    with pytest.raises(ConfigError, match="ridge must be a positive finite number"):
        refit(design, np.zeros(20), np.ones(20), 0.0)


def test_finite_check_refuses_a_non_finite_value_or_slope_alone() -> None:
    """``refit``'s guard raises if the value *or* the slope has a non-finite entry.

    Called on ``_finite`` directly: no data found gives ``refit`` a finite value with an
    overflowing slope (both overflow together with the prior's slope), but the guard must not
    rely on that. Exact inputs, no randomness.
    """
    from ocskills.core.exceptions import SolverError
    from ocskills.learn.regression.lwr_smoother import _finite

    value, slope = np.array([1.0, -2.0]), np.zeros((2, 3))
    np.testing.assert_array_equal(_finite(value, slope), value)
    message = r"^LWR produced non-finite predictions; check the data scale and ridge$"
    for bad in (np.inf, -np.inf, np.nan):
        s = slope.copy()
        s[1, 2] = bad
        with pytest.raises(SolverError, match=message):
            _finite(value, s)  # finite value, non-finite slope
        with pytest.raises(SolverError, match=message):
            _finite(np.array([1.0, bad]), slope)  # non-finite value, finite slope
