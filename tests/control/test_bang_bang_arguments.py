"""The bang-bang local controller's checks at their boundaries (thesis Sec. 3.5.3).

Written against the survivors of the mutation run of ``control/local/bang_bang.py``
(``docs/mutation/control_tracking_local_validation.md``): the defaults, every message in full,
the per-axis minimum times against :func:`axis_min_time` with the velocities of the right
axes, and the acceleration and speed tests of :meth:`BangBangController.profiles` at exact
equality with their ``1 + 1e-9`` tolerance (the values are chosen so that the two sides are the
same float: powers of two and the same product). Deterministic.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from exact_message import full

from ocskills.control.local import (
    AxisProfile,
    BangBangController,
    axis_min_time,
    axis_profile,
    profile_state,
)
from ocskills.core.exceptions import ConfigError, ShapeError


def test_defaults_unit_mass_and_200_steps() -> None:
    """``mass = 1`` (controls are accelerations) and at most 200 steps: a rest-to-rest move
    that needs 201 steps of 0.01 s has no plan, one of 200 steps has (``T* = 2 sqrt(dp)``)."""
    ctrl = BangBangController(np.array([1.0]), 0.01)
    plan = ctrl.plan(np.zeros(2), np.array([1.0, 0.0]))  # T* = 2 s: exactly 200 steps
    assert plan is not None and plan.n_steps == 200
    np.testing.assert_allclose(np.abs(plan.controls), 1.0, rtol=1e-9)  # bang-bang at a_max
    assert ctrl.plan(np.zeros(2), np.array([1.00500625, 0.0])) is None  # T* = 2.005 s: 201
    assert BangBangController(np.array([1.0]), 0.01, max_steps=201).plan(
        np.zeros(2), np.array([1.00500625, 0.0])) is not None


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"max_accel": np.ones((2, 2))}, ShapeError,
     "max_accel must have shape (any,), got shape (2, 2)"),
    ({"max_accel": np.array([])}, ConfigError, "max_accel must be positive per axis, got []"),
    ({"max_accel": np.array([1.0, 0.0])}, ConfigError,
     "max_accel must be positive per axis, got [1. 0.]"),
    ({"mass": 0.0}, ConfigError, "mass must be positive, got 0.0"),
    ({"mass": np.inf}, ConfigError, "mass must be positive, got inf"),
    ({"max_speed": 0.0}, ConfigError, "max_speed must be positive or None, got 0.0"),
])
def test_bad_settings_are_named_in_full(kwargs: dict[str, Any], error: type[Exception],
                                        message: str) -> None:
    settings: dict[str, Any] = {"max_accel": np.ones(2), "dt": 0.1, **kwargs}
    with pytest.raises(error, match=full(message)):
        BangBangController(**settings)


def test_small_single_axis_bounds_are_valid() -> None:
    ctrl = BangBangController(np.array([0.5]), 0.1, mass=1e-300, max_speed=1e-300)
    assert ctrl.n_axes == 1 and ctrl.max_accel[0] == 0.5


def test_start_and_target_shapes_are_named() -> None:
    ctrl = BangBangController(np.ones(2), 0.1)
    with pytest.raises(ShapeError, match=full("start must have shape (4,), got shape (3,)")):
        ctrl.plan(np.zeros(3), np.zeros(4))
    with pytest.raises(ShapeError, match=full("target must have shape (4,), got shape (2,)")):
        ctrl.plan(np.zeros(4), np.zeros(2))


def test_min_times_use_each_axis_velocities() -> None:
    """Three axes with distinct velocities: ``T*_i`` from ``(p_i, v_i)`` with ``v_i`` at
    ``k + i`` of the state (exact: the same function)."""
    a = np.array([1.0, 2.0, 3.0])
    ctrl = BangBangController(a, 0.1)
    x0 = np.array([0.0, 0.1, -0.2, 0.3, -0.4, 0.5])
    x1 = np.array([1.0, -0.5, 0.7, -0.1, 0.2, 0.6])
    expected = [axis_min_time(x0[i], x0[3 + i], x1[i], x1[3 + i], a[i]) for i in range(3)]
    assert ctrl.min_times(x0, x1).tolist() == expected


def test_acceleration_bound_holds_with_its_relative_tolerance() -> None:
    """Rest to rest over ``T = 1``: ``|A| = 4 dp``. ``A = a_max (1 + 1e-9)`` exactly is
    accepted, ``1.5 a_max`` is not."""
    ctrl = BangBangController(np.array([1.0]), 1.0)
    edge = (1.0 + 1e-9) / 4.0
    profs = ctrl.profiles(np.zeros(2), np.array([edge, 0.0]), 1.0)
    assert profs is not None and profs[0].accel == 1.0 * (1 + 1e-9)
    assert ctrl.profiles(np.zeros(2), np.array([1.5 / 4.0, 0.0]), 1.0) is None


def test_speed_bound_checks_the_peak_and_both_ends() -> None:
    """``max(|v_peak|, |v_0|, |v_1|) <= max_speed (1 + 1e-9)``: a start exactly at the
    tolerance is accepted (a constant deceleration, its peak is the start); a peak of 1 with
    both ends at rest is refused, and so is a start of 0.9 whose peak (the profile's minimum
    speed, 0.15) and end (0.1) are slow."""
    ctrl = BangBangController(np.array([10.0]), 1.0, max_speed=0.5)
    s = 0.5 * (1 + 1e-9)
    assert ctrl.profiles(np.array([0.0, s]), np.array([s / 2, 0.0]), 1.0) is not None
    assert ctrl.profiles(np.zeros(2), np.array([0.5, 0.0]), 1.0) is None
    assert ctrl.profiles(np.array([0.0, 0.9]), np.array([0.3, 0.1]), 1.0) is None
    fast_end = ctrl.profiles(np.array([0.3, 0.1]), np.array([0.0, 0.9]), 1.0)
    assert fast_end is None


@pytest.mark.parametrize("seed", range(40))
def test_min_time_is_the_shortest_feasible_duration(seed: int) -> None:
    """``T*`` of eq. (module docstring) is where the synchronized profile first fits: at
    ``T*`` the smallest two-phase profile uses ``|A| = a_max`` (rel 1e-7, the formulas'
    round-off), at ``0.999 T*`` it needs more. Seeded draws with non-zero end velocities of
    both signs (40 seeds: every branch of the sign test ``s``)."""
    rng = np.random.default_rng(100 + seed)
    p0, v0, p1, v1 = rng.uniform(-1.0, 1.0, 4)
    a_max = rng.uniform(0.5, 3.0)
    t_star = axis_min_time(p0, v0, p1, v1, a_max)
    assert abs(axis_profile(p0, v0, p1, v1, t_star).accel) == pytest.approx(a_max, rel=1e-7)
    assert abs(axis_profile(p0, v0, p1, v1, 0.999 * t_star).accel) > a_max


def test_min_time_closed_forms() -> None:
    """Rest to rest ``2 sqrt(dp / a)``; turning back from ``v0 = 1`` to rest at the start
    ``1 + 2 sqrt(1/2)``; a pure velocity change that covers ``dp`` exactly: ``|dv| / a``
    (exact floats: ``dp`` equals the direct distance bit for bit)."""
    assert axis_min_time(0.0, 0.0, 1.0, 0.0, 1.0) == pytest.approx(2.0, rel=1e-15)
    assert axis_min_time(0.0, 1.0, 0.0, 0.0, 1.0) == pytest.approx(1 + 2 * np.sqrt(0.5),
                                                                   rel=1e-15)
    assert axis_min_time(0.0, 0.0, 0.5, 1.0, 1.0) == pytest.approx(1.0, rel=1e-15)
    # the direct change covers dp exactly, moving forward or backward (before the fix the
    # forward cases took the turn-back branch: 2.5 s)
    for p1, v0, v1 in ((0.75, 1.0, 2.0), (0.75, 2.0, 1.0), (-0.75, -1.0, -2.0),
                       (-0.75, -2.0, -1.0)):
        assert axis_min_time(0.0, v0, p1, v1, 2.0) == 0.5, (p1, v0, v1)
    assert axis_min_time(0.0, 0.25, 0.09375, 0.5, 1.0) == 0.25  # v0 + v1 < 1 as well


def test_profile_duration_must_be_positive() -> None:
    with pytest.raises(ConfigError, match=full("profile duration must be positive, got 0.0")):
        axis_profile(0.0, 0.0, 1.0, 0.0, 0.0)


def test_symmetric_profile_below_the_velocity_change_tolerance() -> None:
    """``|dv| <= 1e-9 T max(|e| / T^2, |dv| / T)`` selects the symmetric profile
    ``(4 e / T^2, T / 2, T)`` (exact floats); here ``T = 2``, ``e = 2``: the tolerance is
    ``1e-9``, at equality and at 0.9 of it symmetric, at 1.1 of it not (the two-phase profile
    there is inaccurate: see ``docs/mutation/control_tracking_local_validation.md``)."""
    T = 2.0
    tol = 1e-9 * T * (2.0 / T**2)
    for dv in (0.0, 0.9 * tol, tol):
        assert axis_profile(0.0, 0.0, 2.0, dv, T) == AxisProfile(2.0, 1.0, 2.0), dv
    prof = axis_profile(0.0, 0.0, 2.0, 1.1 * tol, T)
    assert prof != AxisProfile(2.0, 1.0, 2.0) and prof.duration == T


def test_long_profiles_meet_the_boundary_values() -> None:
    """``T = 1e5`` with a velocity change: not symmetric (``|dv| / T`` of the tolerance is a
    rate, not ``|dv| T``); the end state to 1e-6 relative."""
    prof = axis_profile(0.0, 0.0, 5e4, 1.0, 1e5)
    p, v = profile_state(0.0, 0.0, prof, 1e5)
    assert p == pytest.approx(5e4, rel=1e-6) and v == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("v1", [1.1e-9, -1.1e-9, 3e-9, 1e-8, 1e-7, 1e-6, 1e-4])
def test_near_symmetric_profiles_reach_their_target(v1: float) -> None:
    """Velocity changes just above the symmetric-profile tolerance (|dv| > 1e-9 T scale, here
    scale = |e| / T^2 = 0.5): the profile still ends at (p1, v1) to round-off (1e-12 in
    position, 1e-15 in velocity) and switches near T / 2. The textbook root of the quadratic
    in t_1 cancelled there: (0, 0) -> (2, 1.1e-9) in 2 s ended at p = -0.0046."""
    prof = axis_profile(0.0, 0.0, 2.0, v1, 2.0)
    p, v = profile_state(0.0, 0.0, prof, 2.0)
    assert abs(p - 2.0) <= 1e-12 and abs(v - v1) <= 1e-15
    assert abs(prof.switch - 1.0) <= 1e-3 and abs(prof.accel - 2.0) <= 1e-3
