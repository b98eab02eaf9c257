"""Local controllers of ch. 3: straight lines and the synchronized bang-bang controller."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike

from ocskills.control.local import (
    BangBangController,
    StraightLineController,
    axis_min_time,
    axis_profile,
    profile_state,
)
from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.tasks import make_task
from ocskills.tasks.base import EpisodicTask


def _execute(task: EpisodicTask, x0: ArrayLike, controls: FloatArray) -> FloatArray:
    # the task's smooth model f_hat, step by step
    x = np.array(x0, dtype=float)
    for u in controls:
        x = task.dynamics.step(x, u)
    return x


def test_straight_line_reaches_target_on_the_velocity_model() -> None:
    task = make_task("puddle-static")
    ctrl = StraightLineController(np.ones(2), task.dt)
    plan = ctrl.plan(np.array([0.1, 0.1]), np.array([0.33, 0.2]))
    assert plan is not None
    # the slow axis runs at the bound: ceil(0.23 / 0.05) = 5 steps
    assert plan.n_steps == 5 and plan.duration == pytest.approx(0.25, abs=1e-12)
    assert np.all(np.abs(plan.controls) <= 1.0 + 1e-12)
    # exact discretization: round-off tolerance 1e-12
    np.testing.assert_allclose(_execute(task, plan.start, plan.controls), plan.target, atol=1e-12)


def test_straight_line_rejects_far_targets_and_bad_input() -> None:
    ctrl = StraightLineController(np.ones(2), 0.05, max_steps=4)
    assert ctrl.plan(np.zeros(2), np.array([1.0, 0.0])) is None
    with pytest.raises(NonFiniteError,
                       match=r"start must be finite \(no NaN or inf\), found non-finite entries"):
        ctrl.plan(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(ShapeError, match=r"start must have shape \(2,\), got shape \(3,\)"):
        ctrl.plan(np.zeros(3), np.zeros(2))
    with pytest.raises(ConfigError,
                       match=r"max_speed must be positive per coordinate, got \[1\. 0\.\]"):
        StraightLineController(np.array([1.0, 0.0]), 0.05)


@pytest.mark.parametrize("seed", range(5))
def test_axis_profile_hits_both_boundary_values(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p0, v0, p1, v1 = rng.uniform(-1, 1, 4)
    t_star = axis_min_time(p0, v0, p1, v1, 2.0)
    opt = axis_profile(p0, v0, p1, v1, t_star)
    # the time-optimal profile saturates the bound (tolerance: round-off of the formulas)
    assert abs(opt.accel) == pytest.approx(2.0, rel=1e-7)
    for T in (t_star, 1.3 * t_star, 3.0 * t_star):
        prof = axis_profile(p0, v0, p1, v1, T)
        p, v = profile_state(p0, v0, prof, T)
        assert (p, v) == pytest.approx((p1, v1), abs=1e-9)
        assert 0.0 <= prof.switch <= T


def test_bang_bang_axes_arrive_together_in_the_computed_time() -> None:
    task = make_task("puddle-dynamic-2d")  # double integrator, |F_i| <= 2 N, m = 1 kg, dt 0.1 s
    ctrl = BangBangController(np.full(2, 2.0), task.dt, mass=task.mass)
    x0 = np.array([0.2, 0.3, 0.0, 0.1])
    x1 = np.array([0.7, 0.4, 0.2, 0.0])
    t_star = ctrl.min_times(x0, x1)
    assert t_star[0] > t_star[1]  # x is the slow axis, y is slowed down
    plan = ctrl.plan(x0, x1)
    assert plan is not None
    assert plan.n_steps == int(np.ceil(t_star.max() / task.dt - 1e-9))
    # continuous time: every axis' profile of the common duration ends exactly at the target
    profs = ctrl.profiles(x0, x1, plan.duration)
    assert profs is not None
    for i, prof in enumerate(profs):
        assert prof.duration == plan.duration
        p, v = profile_state(x0[i], x0[2 + i], prof, prof.duration)
        assert (p, v) == pytest.approx((x1[i], x1[2 + i]), abs=1e-9)
    # the slowed axis uses less than the bound
    assert abs(profs[1].accel) < 2.0
    assert np.all(np.abs(plan.controls) <= 2.0 + 1e-9)
    # discrete execution on f_hat: velocities exact (1e-9), positions within a_max dt^2 / 4
    x_end = _execute(task, x0, plan.controls)
    np.testing.assert_allclose(x_end[2:], x1[2:], atol=1e-9)
    np.testing.assert_allclose(x_end[:2], x1[:2], atol=2.0 * task.dt**2 / 4)
    # halfway, neither axis has arrived yet (both use the whole duration)
    x_half = _execute(task, x0, plan.controls[: plan.n_steps // 2])
    assert np.all(np.abs(x_half[:2] - x1[:2]) > 1e-3)


def test_bang_bang_speed_limit_and_step_limit() -> None:
    ctrl = BangBangController(np.full(2, 2.0), 0.1, max_speed=0.5, max_steps=50)
    far = np.array([1.0, 0.0, 0.0, 0.0])
    assert ctrl.plan(np.zeros(4), far) is not None  # slows down below 0.5 m/s
    assert ctrl.plan(np.zeros(4), np.array([0.1, 0.0, 0.9, 0.0])) is None  # target too fast
    short = BangBangController(np.full(2, 2.0), 0.1, max_steps=2)
    assert short.plan(np.zeros(4), far) is None
