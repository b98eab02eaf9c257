"""MuJoCo twin: model construction, control clamping, rollouts, divergence and bad inputs."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from ocskills.core.exceptions import (
    ConfigError,
    DivergenceError,
    ModelError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
)
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.sim.build import build_mjspec
from ocskills.sim.twin import MujocoTwin


@pytest.mark.parametrize("name", robot_names())
def test_model_has_no_contacts_damping_or_armature(name: str) -> None:
    spec = robot_spec(name)
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    m = twin.model
    assert m.ngeom > 0  # floor and display capsules exist ...
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)  # ... without contacts
    np.testing.assert_array_equal(m.dof_armature, 0.0)
    np.testing.assert_array_equal(m.dof_damping, 0.0)
    np.testing.assert_array_equal(m.dof_frictionloss, 0.0)
    # masses and inertias are those of the URDF (geoms add nothing)
    for link in spec.links:
        body = m.body(link.name)
        assert body.mass[0] == pytest.approx(link.mass, rel=1e-12)
        assert body.inertia[1] == pytest.approx(link.inertia, rel=1e-12)
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -spec.gravity])
    assert m.opt.timestep == 0.01
    lo, hi = spec.joint_limits
    np.testing.assert_array_equal(m.jnt_limited.astype(bool), np.isfinite(lo))
    np.testing.assert_array_equal(m.jnt_range[np.isfinite(lo)],
                                  np.stack([lo, hi], axis=1)[np.isfinite(lo)])
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], spec.torque_limits)
    np.testing.assert_array_equal(m.actuator_forcerange[:, 0], -spec.torque_limits)
    assert "<actuator>" in twin.xml_text()


def test_controls_are_clamped_to_ctrlrange() -> None:
    spec = robot_spec("arm3")  # 50 Nm motors
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    x0 = np.array([0.1, -0.2, 0.3, 0.0, 0.5, -0.5])
    u = np.array([200.0, -80.0, 10.0])
    applied, clamped = twin.clamp_control(u)
    np.testing.assert_array_equal(applied, [50.0, -50.0, 10.0])
    np.testing.assert_array_equal(clamped, [True, True, False])
    twin.set_state(x0)
    x_big = twin.step(u)
    assert twin.n_clamped == 1
    np.testing.assert_array_equal(twin.data.actuator_force, applied)
    twin.set_state(x0)
    x_clamped = twin.step(applied)
    assert twin.n_clamped == 1  # in range: not counted
    np.testing.assert_array_equal(x_big, x_clamped)  # exact: MuJoCo applied the clamped torque


@pytest.mark.parametrize(("name", "integrator"), [("acrobot", "euler"), ("balancer4", "rk4")])
def test_batch_rollout_equals_loop_of_steps(name: str, integrator: str) -> None:
    spec = robot_spec(name)
    twin = MujocoTwin.from_spec(spec, dt=0.005, integrator=integrator)
    rng = np.random.default_rng(21)
    n, batch, horizon = spec.n_joints, 4, 60
    lo, hi = spec.joint_limits
    q0 = rng.uniform(np.maximum(lo, -1) * 0.5, np.minimum(hi, 1) * 0.5, (batch, n))
    x0 = np.concatenate([q0, rng.normal(0, 0.5, (batch, n))], axis=1)
    u = rng.uniform(-1, 1, (batch, horizon, twin.n_u)) * spec.torque_limits * 0.2
    states = twin.batch_rollout(x0, u)
    assert states.shape == (batch, horizon + 1, 2 * n)
    for b in range(batch):
        loop = twin.rollout(x0[b], u[b])
        np.testing.assert_allclose(states[b], loop, rtol=0, atol=1e-12)  # tol 1e-12
        step_by_step = [x0[b]]
        twin.set_state(x0[b])
        for t in range(horizon):
            step_by_step.append(twin.step(u[b, t]))
        np.testing.assert_allclose(loop, np.array(step_by_step), rtol=0, atol=1e-12)
    # one initial state broadcast over several control sequences
    shared = twin.batch_rollout(x0[0], u)
    np.testing.assert_allclose(shared[1], twin.rollout(x0[0], u[1]), atol=1e-12)


def test_rollout_does_not_touch_query_results() -> None:
    twin = MujocoTwin.from_spec(robot_spec("double_pendulum"), dt=0.01)
    q = np.array([0.3, -0.4])
    m_before = twin.mass_matrix(q)
    twin.set_state([1.0, 1.0, 0.0, 0.0])
    twin.step([1.0, 1.0])
    state = twin.get_state()
    np.testing.assert_array_equal(twin.mass_matrix(q), m_before)
    np.testing.assert_array_equal(twin.get_state(), state)  # queries use scratch data


def test_divergence_is_reported_with_the_step(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to ./MUJOCO_LOG.TXT
    twin = MujocoTwin.from_spec(robot_spec("pendulum"), dt=0.01)
    with pytest.raises(DivergenceError, match="step 0"):
        twin.rollout([0.0, 1e11], np.zeros((5, 1)))  # |qd| > mjMAXVAL: MuJoCo resets
    with pytest.raises(DivergenceError, match="diverged"):
        twin.batch_rollout(np.array([[0.0, 0.0], [0.0, 1e11]]), np.zeros((2, 5, 1)))
    twin.set_state([0.0, 0.0])
    twin.step([0.0])
    twin.data.qvel[:] = 1e11  # blows up during the second step
    with pytest.raises(DivergenceError, match="step 1"):
        twin.step([0.0])


def test_bad_inputs_raise_package_errors() -> None:
    twin = MujocoTwin.from_spec(robot_spec("acrobot"), dt=0.01)
    with pytest.raises(ShapeError, match=r"x must have shape \(4,\)"):
        twin.set_state(np.zeros(3))
    with pytest.raises(NonFiniteError,
                       match=r"x must be finite \(no NaN or inf\), found non-finite entries at"):
        twin.set_state([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"u must have shape \(1,\), got shape \(2,\)"):
        twin.step([1.0, 2.0])  # the acrobot has one motor
    with pytest.raises(NonFiniteError,
                       match=r"u must be finite \(no NaN or inf\), found non-finite entries at"):
        twin.step([np.inf])
    with pytest.raises(ShapeError, match=r"U must have shape \(any, 1\), got shape \(5, 2\)"):
        twin.rollout(np.zeros(4), np.zeros((5, 2)))
    with pytest.raises(ShapeError, match=r"U must have shape \(3, 5, 1\), got shape \(2, 5, 1\)"):
        twin.batch_rollout(np.zeros((3, 4)), np.zeros((2, 5, 1)))
    with pytest.raises(NonFiniteError,
                       match=r"qd must be finite \(no NaN or inf\), found non-finite entries at"):
        twin.forward_dynamics([0.0, 0.0], [np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(ShapeError, match=r"q must have shape \(2,\), got shape \(3,\)"):
        twin.mass_matrix(np.zeros(3))
    with pytest.raises(UnknownNameError, match="valid frame names: .*link2_tip"):
        twin.frame_position("hand", np.zeros(2))
    with pytest.raises(ModelError, match="malformed URDF"):
        MujocoTwin.from_urdf("<robot name='x'><link name='a'>", dt=0.01)
    with pytest.raises(ModelError, match="does not exist"):
        MujocoTwin.from_urdf(robot_spec("acrobot").to_urdf().replace(
            '<parent link="link1"/>', '<parent link="nope"/>'), dt=0.01)
    with pytest.raises(ConfigError, match="unknown integrator"):
        build_mjspec(robot_spec("acrobot"), 0.01, integrator="leapfrog")
    with pytest.raises(ConfigError, match="dt must be"):
        build_mjspec(robot_spec("acrobot"), 0.0)
    with pytest.raises(ModelError, match="positive URDF effort"):
        build_mjspec(robot_spec("acrobot"), 0.01, actuated=["shoulder"])


def test_from_urdf_uses_the_urdf_efforts() -> None:
    twin = MujocoTwin.from_urdf(robot_spec("acrobot").to_urdf(), dt=0.01)
    assert twin.n_u == 1 and twin.actuated_joints == (1,)
    assert mujoco.mj_name2id(twin.model, mujoco.mjtObj.mjOBJ_ACTUATOR, "elbow") == 0


def test_batch_rollout_on_two_threads_equals_one() -> None:
    from ocskills.sim.rollout import batch_rollout

    spec = robot_spec("arm3")
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    rng = np.random.default_rng(22)
    x0 = np.concatenate([rng.uniform(-1, 1, (6, 3)), rng.normal(0, 1, (6, 3))], axis=1)
    u = rng.uniform(-10, 10, (6, 20, 3))
    one = batch_rollout(twin.model, mujoco.MjData(twin.model), x0, u)
    two = batch_rollout(twin.model, [mujoco.MjData(twin.model) for _ in range(2)], x0, u)
    np.testing.assert_array_equal(one, two)  # exact: the same mj_step per rollout
