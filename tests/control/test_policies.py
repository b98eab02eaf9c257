"""Held and scheduled controls: the laws of control.policies against their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.plan import TimeVaryingLinearPolicy
from ocskills.control.policies import HeldPolicy, ScheduledInverseDynamics, ZeroPolicy
from ocskills.control.tracking.controllers import DesiredTrajectory, InverseDynamicsPolicy
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel


def test_held_policy_holds_the_coarse_law() -> None:
    # task step t uses the planning step t // r of the law (exactly; seed 0)
    rng = np.random.default_rng(0)
    law = TimeVaryingLinearPolicy(rng.normal(size=(5, 1, 2)), rng.normal(size=(5, 1)),
                                  np.array([-np.inf]), np.array([np.inf]))
    held = HeldPolicy(law, 3)
    x = np.array([0.3, -0.2])
    for t in range(15):
        np.testing.assert_array_equal(held.act(x, t), law.act(x, t // 3))
    assert not np.array_equal(held.act(x, 2), held.act(x, 3))  # the law changes at t = 3
    for bad in (0, -1, 1.5):
        with pytest.raises(ConfigError, match="positive integer"):
            HeldPolicy(law, bad)  # type: ignore[arg-type]


def test_zero_policy() -> None:
    zero = ZeroPolicy(3)
    u = zero.act(np.ones(6), 7)
    np.testing.assert_array_equal(u, np.zeros(3))
    u[0] = 1.0  # a fresh array every step
    np.testing.assert_array_equal(zero.act(np.ones(6), 8), np.zeros(3))


def test_scheduled_inverse_dynamics() -> None:
    # with constant gains: InverseDynamicsPolicy without feed-forward, clipped (1e-12 rel.);
    # with a schedule: eq. (5.1) with the gains of step t, the last ones past the schedule
    spec = robot_spec("double_pendulum")
    model = SymbolicModel.from_spec(spec)
    rng = np.random.default_rng(1)
    T = 6
    y, yd = rng.normal(size=(T + 1, 2)), rng.normal(size=(T + 1, 2))
    traj = DesiredTrajectory(y, yd)
    lim = spec.torque_limits
    kp, kv = np.array([30.0, 20.0]), np.array([5.0, 4.0])
    const = ScheduledInverseDynamics(model, traj, np.tile(kp, (T, 1)), np.tile(kv, (T, 1)),
                                     -lim, lim)
    ref = InverseDynamicsPolicy(model, traj, kp, kv, feedforward=False, u_low=-lim, u_high=lim)
    k_pos = rng.uniform(1.0, 50.0, size=(T, 2))
    k_vel = rng.uniform(1.0, 10.0, size=(T, 2))
    big = np.full(2, 1e6)
    sched = ScheduledInverseDynamics(model, traj, k_pos, k_vel, -big, big)
    for t in range(T + 1):
        x = rng.normal(scale=0.5, size=4)
        np.testing.assert_allclose(const.act(x, t), ref.act(x, t), rtol=1e-12, atol=1e-12)
        q, qd = x[:2], x[2:]
        i = min(t, T - 1)
        z = k_pos[i] * (y[t] - q) + k_vel[i] * (yd[t] - qd)
        np.testing.assert_allclose(sched.act(x, t), model.mass_matrix(q) @ z + model.bias(q, qd),
                                   rtol=1e-12, atol=1e-12)
    x = np.array([0.0, 0.0, 0.0, 0.0])
    assert np.all(np.abs(ScheduledInverseDynamics(model, traj, 1e5 * k_pos, k_vel, -lim, lim)
                         .act(x, 0)) <= lim)  # clipped to the torque limits
    with pytest.raises(ShapeError, match=r"k_vel must have shape \(6, 2\), got shape \(5, 2\)"):
        ScheduledInverseDynamics(model, traj, k_pos, k_vel[:-1], -lim, lim)
    with pytest.raises(ShapeError, match=r"k_pos must have shape \(any, 2\), got shape \(6, 1\)"):
        ScheduledInverseDynamics(model, traj, k_pos[:, :1], k_vel, -lim, lim)


class _StepRecorder:
    """A law that records the step it is asked for and returns it as the control."""

    def __init__(self) -> None:
        self.steps: list[object] = []

    def act(self, x: np.ndarray, t: int) -> np.ndarray:
        self.steps.append(t)
        return np.array([float(t)])


def test_held_policy_passes_the_integer_planning_step() -> None:
    # u_t = pi(x, t // r): the inner law sees the integer t // r (not t / r), and r = 1
    # (plan_dt = dt) is the identity, exactly
    for ratio, expected in ((3, [0, 0, 0, 1, 1, 1, 2]), (1, [0, 1, 2, 3, 4, 5, 6])):
        inner = _StepRecorder()
        held = HeldPolicy(inner, ratio)
        for t in range(7):
            held.act(np.zeros(2), t)
        assert inner.steps == expected
        assert all(type(s) is int for s in inner.steps)
        assert held.ratio == ratio
    assert HeldPolicy(_StepRecorder(), 2.0).ratio == 2  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^ratio plan_dt / dt must be a positive integer, "
                                          r"got 0$"):
        HeldPolicy(_StepRecorder(), 0)


def test_scheduled_inverse_dynamics_limit_shapes_in_full() -> None:
    spec = robot_spec("double_pendulum")
    model = SymbolicModel.from_spec(spec)
    traj = DesiredTrajectory(np.zeros((4, 2)), np.zeros((4, 2)))
    k = np.ones((3, 2))
    lim = np.ones(2)
    for name, low, high in (("u_low", -np.ones(3), lim), ("u_high", -lim, np.ones(3))):
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape "
                                             rf"\(3,\)$"):
            ScheduledInverseDynamics(model, traj, k, k, low, high)
