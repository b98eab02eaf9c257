"""A MuJoCo twin as the step of the one roll-out loop: single stepper and batched step."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.core.rollout import simulate, simulator_step
from ocskills.robots.catalog import robot_spec
from ocskills.sim.stepping import TwinStepper, batch_step, control_substeps
from ocskills.sim.twin import MujocoTwin


def test_control_substeps() -> None:
    assert control_substeps(0.01, 0.005) == 2
    assert control_substeps(0.03, 0.01) == 3  # 0.03 / 0.01 is not exactly 3 in floating point
    for dt, twin_dt in ((0.01, 0.003), (0.001, 0.002)):
        with pytest.raises(ConfigError, match="whole multiple"):
            control_substeps(dt, twin_dt)


def test_batched_twin_step_equals_the_stepper() -> None:
    # a pendulum (no joint limits, no contacts) swinging under random torques: the batched step
    # (one mujoco.rollout per control step, restarting from (q, qd)) equals the stepper that
    # steps one twin on (1e-12 abs.; seed 0), two MuJoCo steps per control step
    twin = MujocoTwin.from_spec(robot_spec("pendulum"), 0.005)
    rng = np.random.default_rng(0)
    U = rng.normal(scale=2.0, size=(3, 40, 1))
    x0 = np.array([[0.3, 0.0], [-1.0, 0.5], [2.0, -1.0]])
    batch = simulate(batch_step(twin, 2), U, x0)
    for b in range(3):
        stepper = TwinStepper(twin, 2)
        one = simulate(simulator_step(stepper, x0[b]), U[b], x0[b])
        np.testing.assert_allclose(batch.states[b], one.states, rtol=0, atol=1e-12)
    assert np.ptp(batch.states[:, :, 0]) > 0.5  # the pendulums really move
