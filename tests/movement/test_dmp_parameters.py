"""The DMP parameter vector theta = [w_1..w_D, k_pos, k_vel] and its bounds (Table 8.3)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.movement import (
    DMP_PARAMETER_BOUNDS,
    DmpParameters,
    dmp_parameter_bounds,
    parameter_size,
)


def test_table_8_3_bounds() -> None:
    assert DMP_PARAMETER_BOUNDS == {"w": (-100.0, 100.0), "k_pos": (0.0, 100.0),
                                    "k_vel": (0.0, 100.0)}
    lo, hi = dmp_parameter_bounds(4, 10)
    assert lo.shape == hi.shape == (48,) == (parameter_size(4, 10),)  # K D + 2 D
    np.testing.assert_array_equal(lo[:40], -100.0)
    np.testing.assert_array_equal(lo[40:], 0.0)
    np.testing.assert_array_equal(hi, 100.0)


def test_round_trip_and_layout() -> None:
    rng = np.random.default_rng(20)
    lo, hi = dmp_parameter_bounds(3, 5)
    theta = rng.uniform(lo, hi)
    p = DmpParameters.from_vector(theta, 3, 5)
    np.testing.assert_array_equal(p.to_vector(), theta)  # exact round trip
    np.testing.assert_array_equal(p.weights[1], theta[5:10])  # w_2 is the second block of K
    np.testing.assert_array_equal(p.k_pos, theta[15:18])
    np.testing.assert_array_equal(p.k_vel, theta[18:21])
    assert (p.n_dofs, p.n_basis) == (3, 5)
    q = DmpParameters(p.weights, p.k_pos, p.k_vel)
    np.testing.assert_array_equal(DmpParameters.from_vector(q.to_vector(), 3, 5).weights,
                                  p.weights)


def test_bad_vectors() -> None:
    good = np.concatenate([np.zeros(20), np.full(4, 10.0)])  # D = 2, K = 10
    with pytest.raises(ShapeError, match=r"shape \(24,\), got shape \(23,\)"):
        DmpParameters.from_vector(good[:-1], 2, 10)
    bad = good.copy()
    bad[13] = 150.0
    with pytest.raises(BoundsError, match=r"theta\[13\] = 150 \(w\[1, 3\].*\[-100, 100\]"):
        DmpParameters.from_vector(bad, 2, 10)
    bad = good.copy()
    bad[22] = -1.0
    with pytest.raises(BoundsError, match=r"theta\[22\] = -1 \(k_vel\[0\]\).*\[0, 100\]"):
        DmpParameters.from_vector(bad, 2, 10)
    bad = good.copy()
    bad[21] = np.nan
    with pytest.raises(BoundsError, match=r"theta\[21\] = nan \(k_pos\[1\]\).*\[0, 100\]"):
        DmpParameters.from_vector(bad, 2, 10)
    with pytest.raises(BoundsError, match=r"theta\[21\]"):  # NaN even without bound checks
        DmpParameters.from_vector(bad, 2, 10, check_bounds=False)
    bad = good.copy()
    bad[0] = 1e3
    assert DmpParameters.from_vector(bad, 2, 10, check_bounds=False).weights[0, 0] == 1e3
    bad[0] = np.inf
    with pytest.raises(NonFiniteError,
                       match=r"theta must be finite \(no NaN or inf\), found non-finite entries"):
        DmpParameters.from_vector(bad, 2, 10, check_bounds=False)
    with pytest.raises(ConfigError, match="n_dofs"):
        DmpParameters.from_vector(good, 0, 10)
    with pytest.raises(ShapeError, match="k_vel"):
        DmpParameters(np.zeros((2, 10)), np.zeros(2), np.zeros(3))
