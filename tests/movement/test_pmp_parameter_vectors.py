"""PMP parameter vectors of eq. (8.4) written out by hand (sizes, names, bounds, checks, splits).

Written against the mutation run of session 9 (docs/mutation/movement_dmp_splines_pmp.md): every
entry and every message in full on a system with ``N = 3`` phases, ``n_q = 2``, ``n_u = 1``
(blocks ``[d, g_0, g_1, r_0..r_3, h_0]`` of 8 entries, then ``[r_0..r_3, h_0]``). Exact
arithmetic except where stated (``np.log``/``np.exp`` round trips: 1e-12 relative).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.movement.pmp.parameters import (
    PmpBounds,
    check_pmp_theta,
    pmp_factors,
    pmp_parameter_bounds,
    pmp_parameter_names,
    pmp_theta,
    pmp_theta_size,
)

NAMES_3_2_1 = ["d1", "g1[0]", "g1[1]", "r1[0]", "r1[1]", "r1[2]", "r1[3]", "h1[0]",
               "d2", "g2[0]", "g2[1]", "r2[0]", "r2[1]", "r2[2]", "r2[3]", "h2[0]",
               "r3[0]", "r3[1]", "r3[2]", "r3[3]", "h3[0]"]


def test_sizes_and_names_by_hand() -> None:
    assert pmp_theta_size(3, 2, 1) == 21
    assert pmp_theta_size(1, 1, 1) == 3
    assert pmp_theta_size(2, 1, 3) == 1 + 3 + 3 + 2 + 3
    assert pmp_theta_size(np.int64(2), 1, 1) == 8  # type: ignore[arg-type]
    assert pmp_parameter_names(3, 2, 1) == NAMES_3_2_1
    assert pmp_parameter_names(1, 1, 2) == ["r1[0]", "r1[1]", "h1[0]", "h1[1]"]


@pytest.mark.parametrize("args, name, value", [
    ((0, 1, 1), "n_phases", "0"), ((True, 1, 1), "n_phases", "True"),
    ((2.0, 1, 1), "n_phases", "2.0"), ((2, 0, 1), "n_q", "0"), ((2, 1, -1), "n_u", "-1"),
    ((2, 1, False), "n_u", "False"),
])
def test_size_refuses_non_positive_integers_in_full(args: tuple, name: str, value: str) -> None:
    message = re.escape(f"{name} must be a positive integer, got {value}")
    with pytest.raises(ConfigError, match=message):
        pmp_theta_size(*args)
    with pytest.raises(ConfigError, match=message):
        pmp_parameter_names(*args)


def _bounds() -> PmpBounds:
    return PmpBounds(duration=(0.1, 0.7), goal_low=(-1.0, -3.0), goal_high=(2.0, 4.0),
                     precision_low=(1.0, 2.0, 3.0, 4.0), precision_high=(10.0, 20.0, 30.0, 40.0),
                     control_cost_low=(0.5,), control_cost_high=(5.0,))


def test_parameter_bounds_by_hand() -> None:
    lo, hi = pmp_parameter_bounds(_bounds(), 3)
    block_lo = [0.1, -1.0, -3.0, *np.log([1.0, 2.0, 3.0, 4.0, 0.5])]
    block_hi = [0.7, 2.0, 4.0, *np.log([10.0, 20.0, 30.0, 40.0, 5.0])]
    np.testing.assert_array_equal(lo, block_lo * 2 + block_lo[3:])
    np.testing.assert_array_equal(hi, block_hi * 2 + block_hi[3:])
    lo1, hi1 = pmp_parameter_bounds(_bounds(), 1)
    np.testing.assert_array_equal(lo1, block_lo[3:])
    np.testing.assert_array_equal(hi1, block_hi[3:])
    with pytest.raises(ConfigError, match=re.escape("n_phases must be a positive integer, got 0")):
        pmp_parameter_bounds(_bounds(), 0)


def test_check_theta_names_the_first_bad_entry_in_full() -> None:
    lo, hi = pmp_parameter_bounds(_bounds(), 3)
    theta = (lo + hi) / 2
    out = check_pmp_theta(list(theta), lo, hi, NAMES_3_2_1)
    np.testing.assert_array_equal(out, theta)
    assert out is not theta
    same = check_pmp_theta(theta, lo, hi)
    same[0] = 99.0
    assert theta[0] == (0.1 + 0.7) / 2  # a copy, not a view
    bad = theta.copy()
    bad[9] = 2.5  # g2[0] above 2
    with pytest.raises(BoundsError, match=re.escape(
            "theta[9] (g2[0]) = 2.5 must be a finite parameter in [-1, 2]")) as info:
        check_pmp_theta(bad, lo, hi, NAMES_3_2_1)
    assert "entries are invalid" not in str(info.value)
    bad[7] = np.log(0.4)  # h1[0] below log 0.5, the first of two
    with pytest.raises(BoundsError, match=re.escape(
            f"theta[7] (h1[0]) = {np.log(0.4):g} must be a finite log importance factor in "
            f"[{np.log(0.5):g}, {np.log(5.0):g}]; 2 entries are invalid")):
        check_pmp_theta(bad, lo, hi, NAMES_3_2_1)
    with pytest.raises(BoundsError, match=re.escape(
            f"theta[7] = {np.log(0.4):g} must be a finite parameter in "
            f"[{np.log(0.5):g}, {np.log(5.0):g}]; 2 entries are invalid")):
        check_pmp_theta(bad, lo, hi)
    np.testing.assert_array_equal(check_pmp_theta(bad, lo, hi, check_bounds=False), bad)
    edge = lo.copy()  # both ends are inside
    np.testing.assert_array_equal(check_pmp_theta(edge, lo, hi), lo)
    np.testing.assert_array_equal(check_pmp_theta(hi, lo, hi), hi)


def test_check_theta_refuses_non_finite_entries_before_the_bounds() -> None:
    lo, hi = pmp_parameter_bounds(_bounds(), 3)
    theta = (lo + hi) / 2
    theta[12] = 100.0  # out of bounds, but the NaN is reported
    theta[16] = np.nan  # r3[0]
    message = re.escape(f"theta[16] (r3[0]) = nan must be a finite log importance factor in "
                        f"[{np.log(1.0):g}, {np.log(10.0):g}]")
    with pytest.raises(BoundsError, match=message + "$"):
        check_pmp_theta(theta, lo, hi, NAMES_3_2_1)
    theta[20] = np.inf
    with pytest.raises(BoundsError, match=message + "; 2 entries are invalid"):
        check_pmp_theta(theta, lo, hi, NAMES_3_2_1, check_bounds=False)


def test_check_theta_shape_message_lists_the_names() -> None:
    lo, hi = pmp_parameter_bounds(_bounds(), 1)
    names = pmp_parameter_names(1, 2, 1)
    with pytest.raises(ShapeError, match=re.escape(
            "PMP theta (eq. (8.4) without the fixed final goal and duration: r1[0], r1[1], "
            "r1[2], r1[3], h1[0]) must have shape (5,), got shape (4,)")):
        check_pmp_theta(lo[:4], lo, hi, names)
    with pytest.raises(ShapeError, match=re.escape(
            "PMP theta (eq. (8.4) without the fixed final goal and duration) must have shape "
            "(5,)")):
        check_pmp_theta(lo[:4], lo, hi)
    with pytest.raises(ShapeError, match=re.escape(
            "theta must have shape (any,), got shape (1, 5)") + "$"):
        check_pmp_theta(np.zeros((1, 5)), lo, hi)


def test_check_theta_kind_follows_the_names_first_letter() -> None:
    """Caller names: ``r...``/``h...`` are log importance factors, any other (also an empty
    name, which raised IndexError before session 10) a parameter."""
    lo, hi = pmp_parameter_bounds(_bounds(), 1)
    for names, kind in ((["X0", "r1", "r2", "r3", "h"], "parameter"),
                        (["r0", "X1", "X2", "X3", "X4"], "log importance factor"),
                        (["", "r1", "r2", "r3", "h"], "parameter")):  # IndexError before
        with pytest.raises(BoundsError, match=re.escape(
                f"theta[0] ({names[0]}) = 100 must be a finite {kind} in "
                f"[{lo[0]:g}, {hi[0]:g}]") + "$"):
            check_pmp_theta(np.r_[100.0, hi[1:]], lo, hi, names)


def _factors() -> dict[str, np.ndarray]:
    return {"durations": np.array([0.2, 0.3]), "goals": np.array([[1.0, -1.0], [0.5, 2.0]]),
            "precisions": np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0],
                                    [9.0, 10.0, 11.0, 12.0]]),
            "control_costs": np.array([[0.1], [0.2], [0.3]])}


def _theta_by_hand() -> np.ndarray:
    return np.array([0.2, 1.0, -1.0, *np.log([1.0, 2.0, 3.0, 4.0, 0.1]),
                     0.3, 0.5, 2.0, *np.log([5.0, 6.0, 7.0, 8.0, 0.2]),
                     *np.log([9.0, 10.0, 11.0, 12.0, 0.3])])


def test_theta_and_factors_by_hand() -> None:
    f = _factors()
    theta = pmp_theta(**f)
    np.testing.assert_array_equal(theta, _theta_by_hand())
    back = pmp_factors(theta, 3, 2, 1)
    assert sorted(back) == ["control_costs", "durations", "goals", "precisions"]
    np.testing.assert_array_equal(back["durations"], f["durations"])
    np.testing.assert_array_equal(back["goals"], f["goals"])
    for key in ("precisions", "control_costs"):
        assert back[key].shape == f[key].shape
        np.testing.assert_allclose(back[key], f[key], rtol=1e-12, atol=0)
    theta_list = list(theta)
    split = pmp_factors(theta_list, 3, 2, 1)
    split["durations"][0] = 9.0
    split["goals"][0, 0] = 9.0
    assert theta_list[0] == 0.2 and theta_list[1] == 1.0
    # one phase: no durations, no goals
    # (before the fix: numpy's ValueError "cannot reshape array of size 0")
    one = pmp_theta([], np.zeros((0, 1)), [[2.0, 3.0]], [[0.5]])
    np.testing.assert_array_equal(one, np.log([2.0, 3.0, 0.5]))
    only = pmp_factors(one, 1, 1, 1)
    assert only["durations"].shape == (0,) and only["goals"].shape == (0, 1)
    # a scalar duration and a flat goal list for N = 2
    two = pmp_theta(0.2, [1.0, -1.0], f["precisions"][1:], f["control_costs"][1:])
    np.testing.assert_array_equal(two, [0.2, 1.0, -1.0, *np.log([5.0, 6.0, 7.0, 8.0, 0.2]),
                                        *np.log([9.0, 10.0, 11.0, 12.0, 0.3])])


def test_theta_and_factors_messages_in_full() -> None:
    f = _factors()
    for key, value in (("precisions", 0.0), ("control_costs", -1.0), ("precisions", -1.0),
                       ("control_costs", 0.0)):
        bad = dict(f)
        bad[key] = f[key].copy()
        bad[key][2, 0] = value
        with pytest.raises(ConfigError, match="^" + re.escape(
                "PMP precisions and control costs must be > 0 (theta holds their logs)") + "$"):
            pmp_theta(**bad)
    with pytest.raises(ShapeError, match=re.escape("control_costs must have shape (3, any)")):
        pmp_theta(f["durations"], f["goals"], f["precisions"], f["control_costs"][:2])
    with pytest.raises(ShapeError,
                       match=re.escape("durations must have shape (2,), got shape (3,)")):
        pmp_theta([0.1, 0.2, 0.3], f["goals"], f["precisions"], f["control_costs"])
    with pytest.raises(ShapeError,
                       match=re.escape("goals must have shape (2, 2), got shape (2, 1)")):
        pmp_theta(f["durations"], [[1.0], [2.0]], f["precisions"], f["control_costs"])
    with pytest.raises(ShapeError, match=re.escape("precisions must have shape (any, any)")):
        pmp_theta(f["durations"], f["goals"], [1.0, 2.0], f["control_costs"])
    with pytest.raises(ShapeError,
                       match=re.escape("theta must have shape (21,), got shape (20,)")):
        pmp_factors(_theta_by_hand()[:20], 3, 2, 1)
    with pytest.raises(ConfigError, match=re.escape("n_u must be a positive integer, got 0")):
        pmp_factors(_theta_by_hand(), 3, 2, 0)


def test_theta_refuses_text_and_odd_goal_counts_in_full() -> None:
    f = _factors()
    with pytest.raises(ShapeError, match=re.escape(
            "goals must have shape (2, 2), got shape (3,)")):
        pmp_theta(f["durations"], [1.0, 2.0, 3.0], f["precisions"], f["control_costs"])
    with pytest.raises(ShapeError, match="durations must be numeric"):
        pmp_theta(["0.2", "0.3"], f["goals"], f["precisions"], f["control_costs"])
    with pytest.raises(ShapeError, match="goals must be numeric"):
        pmp_theta(f["durations"], [["1", "2"], ["3", "4"]], f["precisions"], f["control_costs"])


def test_theta_refuses_an_odd_state_size_in_full() -> None:
    """``n_x = 2 n_q``: an odd width of ``precisions`` fits no layout of eq. (8.4).

    Before the fix, ``n_x = 3`` with one goal entry per free phase (``n_x // 2 = 1``) gave a
    10-entry vector, which is ``pmp_theta_size(2, n_q, 1)`` for no ``n_q`` (8 or 13).
    """
    with pytest.raises(ConfigError, match=re.escape(
            "PMP precisions need states x = [q, qd] (even n_x), got n_x = 3") + "$"):
        pmp_theta([0.2], [[1.0]], np.ones((2, 3)), np.ones((2, 1)))
    assert {pmp_theta_size(2, n_q, 1) for n_q in (1, 2)} == {8, 13}
