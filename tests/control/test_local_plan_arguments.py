"""Local controllers of ch. 3 at their boundaries: the profile's state, step counts, messages.

Written against the survivors of the mutation run of ``control/local/``
(``docs/mutation/control_tracking_local_validation.md``): :func:`profile_state` on the first
phase (no test evaluated it before the switch), the whole-step rounding of both controllers at
exact multiples of ``dt``, one step for a tiny move, ``max_steps`` at equality, the plans'
end points, and every message in full. Deterministic.
"""

from __future__ import annotations

import numpy as np
import pytest
from exact_message import full

from ocskills.control.local import (
    AxisProfile,
    BangBangController,
    StraightLineController,
    profile_state,
)
from ocskills.control.local.bang_bang import step_mean_accelerations
from ocskills.control.local.local_plan import check_plan_options
from ocskills.core.exceptions import ConfigError, ShapeError


@pytest.mark.parametrize("prof", [AxisProfile(1.5, 0.7, 2.0), AxisProfile(-2.0, 0.0, 1.0),
                                  AxisProfile(0.5, 1.0, 1.0)])
def test_profile_state_integrates_the_two_phase_acceleration(prof: AxisProfile) -> None:
    """``p(0) = p0``, ``v(0) = v0``, ``dp/dtau = v`` and ``dv/dtau = +A`` before the switch,
    ``-A`` after it (central differences, step 1e-6: error below 1e-8); continuous at the
    switch (1e-12)."""
    p0, v0, h = 0.3, -0.8, 1e-6
    assert profile_state(p0, v0, prof, 0.0) == (p0, v0)
    for tau in np.linspace(0.05, prof.duration - 0.05, 9):
        (pm, vm), (pp, vp) = (profile_state(p0, v0, prof, tau + d) for d in (-h, h))
        if abs(tau - prof.switch) < 2 * h:
            continue
        sign = 1.0 if tau < prof.switch else -1.0
        _, v = profile_state(p0, v0, prof, tau)
        assert (pp - pm) / (2 * h) == pytest.approx(v, abs=1e-8)
        assert (vp - vm) / (2 * h) == pytest.approx(sign * prof.accel, abs=1e-8)
    before = profile_state(p0, v0, prof, prof.switch * (1 - 1e-15))
    assert before == pytest.approx(profile_state(p0, v0, prof, prof.switch), abs=1e-12)


def test_bang_bang_plan_ends_and_a_tiny_move_takes_one_step() -> None:
    ctrl = BangBangController(np.ones(1), 0.1)
    x0, x1 = np.array([0.0, 0.0]), np.array([1e-4, 0.0])
    plan = ctrl.plan(x0, x1)
    assert plan is not None and plan.n_steps == 1
    np.testing.assert_array_equal(plan.start, x0)
    np.testing.assert_array_equal(plan.target, x1)
    assert plan.start is not x0 and plan.target is not x1  # copies


def test_straight_line_steps_at_exact_multiples_and_max_steps() -> None:
    """``n = ceil(T* / dt)``: ``T* = 0.5 = 5 dt`` exactly (1 / 2 and 0.1 * 5 are the same
    float ratio) is 5 steps, not 6; ``n = max_steps`` is allowed; a tiny move is one step;
    the default ``max_steps`` is 1000."""
    ctrl = StraightLineController(np.array([2.0, 4.0]), 0.125, max_steps=4)
    plan = ctrl.plan(np.zeros(2), np.array([1.0, 0.5]))  # T* = 0.5 s = 4 steps of 0.125 s
    assert ctrl.min_time(np.zeros(2), np.array([1.0, 0.5])) == 0.5
    assert plan is not None and plan.n_steps == 4
    np.testing.assert_array_equal(plan.controls, np.tile([2.0, 1.0], (4, 1)))
    assert ctrl.plan(np.zeros(2), np.array([1.0 + 1e-6, 0.0])) is None  # 5 steps > 4
    tiny = ctrl.plan(np.zeros(2), np.array([1e-6, 0.0]))
    assert tiny is not None and tiny.n_steps == 1
    default = StraightLineController(np.ones(1), 0.001)
    assert default.max_steps == 1000
    assert default.plan(np.zeros(1), np.ones(1)) is not None  # 1000 steps
    assert default.plan(np.zeros(1), np.array([1.0 + 1e-6])) is None  # 1001


@pytest.mark.parametrize(("make", "error", "message"), [
    (lambda: StraightLineController(np.ones((1, 2)), 0.1), ShapeError,
     "max_speed must have shape (any,), got shape (1, 2)"),
    (lambda: StraightLineController(np.array([]), 0.1), ConfigError,
     "max_speed must be positive per coordinate, got []"),
    (lambda: StraightLineController(np.ones(1), np.inf), ConfigError,
     "dt must be a positive time step [s], got inf"),
    (lambda: StraightLineController(np.ones(1), 0.0), ConfigError,
     "dt must be a positive time step [s], got 0.0"),
    (lambda: StraightLineController(np.ones(1), 0.1, max_steps=0), ConfigError,
     "max_steps must be >= 1, got 0"),
    (lambda: StraightLineController(np.ones(2), 0.1).plan(np.zeros(2), np.zeros(3)),
     ShapeError, "target must have shape (2,), got shape (3,)"),
])
def test_local_controller_messages_in_full(make: object, error: type[Exception],
                                           message: str) -> None:
    with pytest.raises(error, match=full(message)):
        make()  # type: ignore[operator]


def test_single_coordinate_and_one_step_limits_are_valid() -> None:
    ctrl = StraightLineController(np.array([0.5]), 0.1, max_steps=1)
    assert ctrl.max_steps == 1 and ctrl.max_speed.tolist() == [0.5]
    assert check_plan_options(1e-300, 1) == (1e-300, 1)


@pytest.mark.parametrize("dt", [2.0, 0.5])
def test_step_means_of_the_profile(dt: float) -> None:
    """Mean acceleration per step of ``+1`` on ``[0, 3)``, ``-1`` on ``[3, 6]``: ``+1`` on the
    steps before the switch, ``-1`` after it, and the average on the step that contains it
    (exact binary fractions; a step longer than 1 s included)."""
    prof = AxisProfile(1.0, 3.0, 6.0)
    n = int(6.0 / dt)
    t = np.arange(n) * dt
    expected = np.where(t + dt <= 3.0, 1.0, np.where(t >= 3.0, -1.0, (2 * (3.0 - t) - dt) / dt))
    np.testing.assert_array_equal(step_mean_accelerations(prof, dt, n), expected)
