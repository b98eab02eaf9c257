"""Shared option checks and the properties the task base derives from the options."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.tasks import make_task, task_names, task_options
from ocskills.tasks.base import EpisodicTask, symmetric_bounds
from ocskills.tasks.options import (
    check_interval,
    check_nonnegative,
    check_positive,
    check_steps,
    duration_steps,
)
from ocskills.tasks.rigid import PushBalanceTask, RigidBodyTask
from ocskills.tasks.viapoint import ViaPointTask


def test_check_steps_accepts_whole_numbers_only() -> None:
    assert check_steps("n", 3) == 3
    assert check_steps("n", 150.0) == 150
    assert check_steps("n", np.int64(7)) == 7
    for bad in (0, -2, 2.5, True, np.inf, np.nan, "3", None):
        with pytest.raises(ConfigError, match="n must be a positive integer"):
            check_steps("n", bad)


def test_duration_steps_counts_whole_multiples_of_dt() -> None:
    assert duration_steps("duration", 0.5, 0.01) == 50
    assert duration_steps("via_time", 0.3, 0.01) == 30  # 0.3 / 0.01 = 29.999999999999996
    assert duration_steps("duration", 5.0, 0.01) == 500
    assert duration_steps("duration", 0.01, 0.01) == 1  # one step is a positive multiple
    for bad in (0.305, 0.0, -0.5, np.inf, np.nan, 0.004):
        with pytest.raises(ConfigError, match="duration .* must be a positive multiple of dt"):
            duration_steps("duration", bad, 0.01)
    for dt in (0.0, -0.01, np.inf):
        with pytest.raises(ConfigError, match="dt must be a positive finite time step"):
            duration_steps("duration", 0.5, dt)


def test_check_interval() -> None:
    assert check_interval("r", (0, 25)) == (0.0, 25.0)
    assert check_interval("r", [1.5, 1.5]) == (1.5, 1.5)
    for bad in ((2.0, 1.0), (0.0, np.inf), (np.nan, 1.0)):
        with pytest.raises(ConfigError, match="r must be finite with lower <= upper"):
            check_interval("r", bad)
    for not_a_pair in ((1.0,), (0.0, 1.0, 2.0), 3.0, ("a", "b")):
        with pytest.raises(ConfigError, match="pair"):
            check_interval("r", not_a_pair)


def test_weight_checks_name_the_task_and_the_option() -> None:
    @dataclasses.dataclass
    class Options:
        name: str = "demo"
        w: float = 1.0
        v: float = 0.0

    check_nonnegative(Options(), "w", "v")
    check_positive(Options(), "w")
    with pytest.raises(ConfigError, match="demo: v must be positive"):
        check_positive(Options(), "w", "v")
    for bad in (-1.0, np.nan, np.inf, True):
        with pytest.raises(ConfigError, match="demo: w must be >= 0"):
            check_nonnegative(Options(w=bad), "w")

    class Unnamed:  # no name, or an empty one: the class name labels the message
        w = -1.0

    with pytest.raises(ConfigError, match=r"^Unnamed: w must be >= 0, got -1\.0$"):
        check_nonnegative(Unnamed(), "w")
    with pytest.raises(ConfigError, match=r"^Options: w must be positive and finite, got 0\.0$"):
        check_positive(Options(name="", w=0.0), "w")


def test_symmetric_bounds() -> None:
    lo, hi = symmetric_bounds(np.array([70.0, 500.0]))
    np.testing.assert_array_equal(lo, [-70.0, -500.0])
    np.testing.assert_array_equal(hi, [70.0, 500.0])
    lo, hi = symmetric_bounds(2.0, 3)
    np.testing.assert_array_equal(hi, [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(lo, -hi)
    lo, hi = symmetric_bounds(np.inf, 1)
    assert lo[0] == -np.inf and hi[0] == np.inf
    hi[0] = 0.0
    assert lo[0] == -np.inf  # independent arrays
    lo, hi = symmetric_bounds(np.array([1, 2]))  # integers become floats
    assert lo.dtype == hi.dtype == np.float64
    np.testing.assert_array_equal(lo, [-1.0, -2.0])
    lo, hi = symmetric_bounds(np.array([[0.0, 3.0]]))  # flattened; a zero width is valid
    assert lo.shape == hi.shape == (2,)
    np.testing.assert_array_equal(hi, [0.0, 3.0])
    lo, hi = symmetric_bounds(4.0)  # a scalar without n: one component
    assert lo.shape == hi.shape == (1,) and hi[0] == 4.0 and lo[0] == -4.0
    for bad, shown in ((np.array([-1.0, 1.0]), r"\[-1\.  1\.\]"), (np.nan, r"\[nan\]"),
                       (-0.5, r"\[-0\.5\]")):
        with pytest.raises(ConfigError, match=rf"^bounds need half widths >= 0, got {shown}$"):
            symmetric_bounds(bad)
    with pytest.raises(ConfigError, match=r"^bounds need half widths >= 0, got \[-1\. -1\.\]$"):
        symmetric_bounds(-1.0, 2)


SEQUENTIAL = [n for n in task_names() if n != "cannon"]


@pytest.mark.parametrize("name", SEQUENTIAL)
def test_shared_properties_follow_the_options(name: str) -> None:
    task = make_task(name, noise_std=0.25)
    assert isinstance(task, EpisodicTask)
    np.testing.assert_array_equal(task.control_noise_std, np.full(task.n_u, 0.25))
    assert task.horizon == task.horizon_steps
    assert task.dynamics is task._dyn
    if "duration" in task_options(name):
        # given by a duration: horizon_steps is derived, not an option
        assert "horizon_steps" not in task_options(name)
        assert isinstance(task, PushBalanceTask | ViaPointTask)  # the tasks with a duration
        assert task.horizon == round(task.duration / task.dt)
        longer = make_task(name, duration=2 * task.duration)
        assert isinstance(longer, EpisodicTask) and longer.horizon == 2 * task.horizon
    else:
        shorter = make_task(name, horizon_steps=7)
        assert isinstance(shorter, EpisodicTask) and shorter.horizon == 7
    if isinstance(task, RigidBodyTask):
        lo, hi = task.control_bounds
        np.testing.assert_array_equal(hi, task.spec.torque_limits)
        np.testing.assert_array_equal(lo, -task.spec.torque_limits)


@pytest.mark.parametrize(("name", "options", "message"), [
    ("pendulum-swingup", {"c2": -1.0}, "pendulum-swingup: c2 must be >= 0"),
    ("pendulum-swingup", {"horizon_steps": 0}, "horizon_steps must be a positive integer"),
    ("acrobot-swingup", {"substeps": 1.5}, "substeps must be a positive integer"),
    ("balance2-push", {"duration": 0.055}, "duration .* positive multiple of dt"),
    ("balance2-push", {"push_range": (5.0, 1.0)}, "push_range must be finite"),
    ("balance2-push", {"fall_penalty": -1.0}, "penalty must be >= 0"),
    ("viapoint-1d", {"via_time": 0.0}, "via_time .* positive multiple of dt"),
    ("viapoint-1d", {"via_time": 0.6}, r"via_time must lie in \(0, duration\]"),
    ("puddle-static", {"max_speed": 0.0}, "puddle-static: max_speed must be positive"),
    ("puddle-dynamic-2d", {"border_cost": -5.0}, "border_cost must be >= 0"),
    ("arm3-reach", {"collision_checks": 0}, "collision_checks must be a positive integer"),
    ("arm3-reach", {"noise_std": -0.1}, "arm3-reach: noise_std must be >= 0"),
    ("cannon", {"wind_range": (1.0, 0.0)}, "cannon wind_range must be finite"),
])
def test_tasks_reject_bad_options(name: str, options: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        make_task(name, **options)


def test_push_balance_fall_is_the_joint_range() -> None:
    task = make_task("balance2-push")
    assert isinstance(task, PushBalanceTask)
    lo, hi = task.joint_ranges
    inside = np.concatenate([0.5 * (lo + hi), np.zeros(2)])
    assert not task.fallen(inside) and not task.terminated(inside)
    for j in range(2):
        for edge, step in ((hi, 1e-9), (lo, -1e-9)):
            x = inside.copy()
            x[j] = edge[j]
            assert not task.fallen(x)  # on the boundary: still standing
            x[j] = edge[j] + step
            assert task.fallen(x) and task.terminated(x)
    x0 = task.initial_state(np.random.default_rng(0), np.array([10.0]))
    np.testing.assert_array_equal(x0[:2], 0.0)
    np.testing.assert_array_equal(x0[2:], task.initial_velocity(np.array([10.0])))


def test_mujoco_backend_twin_has_no_joint_limits() -> None:
    # the ranges end the episode; the twin must not stop the joints there
    sim = make_task("balance2-push", push=25.0).simulator()
    assert sim.twin.limited_joints == ()
    np.testing.assert_array_equal(sim.twin.model.jnt_range, [[-0.8, 0.4], [-0.1, 1.5]])
