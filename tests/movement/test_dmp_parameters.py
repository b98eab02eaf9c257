"""The DMP parameter vector theta = [w_1..w_D, k_pos, k_vel] and its bounds (Table 8.3)."""

from __future__ import annotations

import re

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


def test_sizes_are_positive_integers_named_in_full() -> None:
    """``K D + 2 D`` from the smallest sizes up; ``True`` is not a size (bool is an int)."""
    assert parameter_size(1, 1) == 3
    assert parameter_size(np.int64(2), 10) == 24  # type: ignore[arg-type]
    for args, name, got in (((0, 10), "n_dofs", "0"), ((2, 0), "n_basis", "0"),
                            ((True, 10), "n_dofs", "True"), ((2, 2.0), "n_basis", "2.0")):
        with pytest.raises(ConfigError, match=rf"^{name} must be a positive integer, got {got}$"):
            parameter_size(*args)


def test_index_names_at_each_block_boundary() -> None:
    """The first gain after the weights is ``k_pos[0]``; weight names use integer division."""
    good = np.concatenate([np.zeros(20), np.full(4, 10.0)])  # D = 2, K = 10
    for i, name, value, box in ((20, "k_pos[0]", -1.0, "[0, 100]"),
                                (19, "w[1, 9] (weight 9 of DoF 1)", 101.0, "[-100, 100]"),
                                (3, "w[0, 3] (weight 3 of DoF 0)", -101.0, "[-100, 100]")):
        bad = good.copy()
        bad[i] = value
        with pytest.raises(BoundsError,
                           match=rf"^theta\[{i}\] = {value:g} \({re.escape(name)}\) must lie in "
                                 rf"{re.escape(box)}$"):
            DmpParameters.from_vector(bad, 2, 10)


def test_bounds_are_closed_and_several_bad_entries_are_counted() -> None:
    """Entries exactly at Table 8.3's bounds are valid; the message counts the invalid ones."""
    lo, hi = dmp_parameter_bounds(2, 3)
    np.testing.assert_array_equal(DmpParameters.from_vector(lo, 2, 3).to_vector(), lo)
    np.testing.assert_array_equal(DmpParameters.from_vector(hi, 2, 3).to_vector(), hi)
    for bad_entries in ([1, 4], [1, 4, 9]):
        bad = hi.copy()
        bad[bad_entries] = 200.0
        with pytest.raises(BoundsError,
                           match=r"^theta\[1\] = 200 \(w\[0, 1\] \(weight 1 of DoF 0\)\) must lie "
                                 rf"in \[-100, 100\]; {len(bad_entries)} entries are invalid$"):
            DmpParameters.from_vector(bad, 2, 3)


def test_vector_shape_errors_in_full() -> None:
    good = np.zeros(24)  # D = 2, K = 10
    with pytest.raises(ShapeError, match=r"^theta must have shape \(any,\), got shape \(1, 24\)$"):
        DmpParameters.from_vector(good[None], 2, 10)
    with pytest.raises(ShapeError, match=r"^theta \(K D \+ 2 D for D=2, K=10\) must have shape "
                                         r"\(24,\), got shape \(25,\)$"):
        DmpParameters.from_vector(np.zeros(25), 2, 10)


def test_parameters_convert_and_check_each_field() -> None:
    """Lists become float64 arrays; one basis function is enough; each bad field is named."""
    p = DmpParameters([[1, 2]], [3], [4])  # type: ignore[arg-type]
    for field, value in (("weights", [[1.0, 2.0]]), ("k_pos", [3.0]), ("k_vel", [4.0])):
        a = getattr(p, field)
        assert isinstance(a, np.ndarray) and a.dtype == np.float64, field
        np.testing.assert_array_equal(a, value)
    one = DmpParameters(np.ones((2, 1)), np.zeros(2), np.zeros(2))
    assert (one.n_dofs, one.n_basis) == (2, 1)
    wanted = r"^weights must have shape \(any, any\), got shape "
    for weights, shape in ((np.zeros((0, 3)), "(0, 3)"), (np.zeros((2, 0)), "(2, 0)"),
                           (np.zeros(2), "(2,)")):
        with pytest.raises(ShapeError, match=wanted + re.escape(shape) + "$"):
            DmpParameters(weights, np.zeros(2), np.zeros(2))
    with pytest.raises(ShapeError, match=r"^k_pos must have shape \(2,\), got shape \(3,\)$"):
        DmpParameters(np.zeros((2, 4)), np.zeros(3), np.zeros(2))
    with pytest.raises(ShapeError, match=r"^k_vel must have shape \(2,\), got shape \(1,\)$"):
        DmpParameters(np.zeros((2, 4)), np.zeros(2), np.zeros(1))
