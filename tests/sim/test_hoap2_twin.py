"""The HOAP-2-like humanoid in MuJoCo: model layout, standing on the floor, centre of pressure."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ShapeError
from ocskills.robots.hoap2 import NOMINAL_POSTURE, hoap2
from ocskills.sim.foot_pressure import center_of_pressure, foot_pressure, measured_cop
from ocskills.sim.tree_twin import TreeTwin

SPEC = hoap2()
#: Position-servo gains of the standing tests [Nm/rad], [Nm s/rad] (implicit integration).
KP, KV = 100.0, 1.0


def test_model_layout() -> None:
    twin = TreeTwin.from_spec(SPEC, servo_kp=KP, servo_kv=KV, integrator="implicitfast")
    m = twin.model
    assert (twin.nq, twin.nv, m.nu) == (32, 31, 25)
    assert m.joint(0).name == "root" and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert twin.joint_names == SPEC.joint_names
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert float(np.sum(m.body_mass)) == pytest.approx(7.15, abs=1e-12)
    touch = [m.sensor(i).name for i in range(m.nsensor)
             if m.sensor_type[i] == mujoco.mjtSensor.mjSENS_TOUCH]
    assert len(touch) == 8
    assert {m.geom(i).name for i in range(m.ngeom)} == {"floor", "left_sole_box", "right_sole_box"}
    knee = m.actuator("right_knee")
    np.testing.assert_allclose(knee.ctrlrange, np.radians([-1.0, 130.0]), atol=0)
    np.testing.assert_array_equal(knee.forcerange, [-9.0, 9.0])
    assert knee.gainprm[0] == KP and knee.biasprm[2] == -KV


def _standing(seconds: float) -> tuple[TreeTwin, np.ndarray]:
    """Twin after ``seconds`` of standing on the floor in the nominal posture (servos hold it)."""
    twin = TreeTwin.from_spec(SPEC, dt=0.002, servo_kp=KP, servo_kv=KV, integrator="implicitfast")
    qpos = twin.neutral()
    for name, value in NOMINAL_POSTURE.items():
        qpos[7 + twin.joint_names.index(name)] = value
    qpos[2] = -twin.frame_placement("left_sole", qpos)[2, 3]  # soles on the floor
    twin.set_state(qpos)
    for _ in range(round(seconds / 0.002)):
        twin.step(qpos[7:])
    return twin, qpos


def _contact_cop(twin: TreeTwin) -> np.ndarray:
    """CoP of MuJoCo's contact normal forces (mj_contactForce), for comparison."""
    m, d = twin.model, twin.data
    total, moment = 0.0, np.zeros(2)
    force = np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, force)
        total += force[0]
        moment += force[0] * d.contact[i].pos[:2]
    return moment / total


def test_standing_two_seconds_on_the_floor() -> None:
    # 2 s (1000 steps of 2 ms) with the servos holding the nominal posture: the robot stays up
    # (pelvis within 5 mm of its start), the CoM over the double-support polygon, the 8 touch
    # sensors carry the weight (rel. 1e-4: the servos still settle, 1.4e-5 here), the CoP from
    # the sensors equals the CoP of MuJoCo's contact forces (1e-9 m: the contacts sit at the
    # corner sites) and the CoM projection at rest (0.5 mm; 0.1 mm here, the polygon centre
    # is 2 mm away)
    twin, start = _standing(2.0)
    assert np.max(np.abs(twin.data.qpos[:3] - start[:3])) < 5e-3
    corners = np.stack([twin.frame_placement(f, twin.data.qpos)[:2, 3] for f in SPEC.frame_names
                        if "_sole_" in f])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    np.testing.assert_allclose(hi - lo, [0.095, 0.143], atol=2e-3)  # the polygon, 9.5 x 14.3 cm
    com = twin.com(twin.data.qpos)
    assert np.all(lo < com[:2]) and np.all(com[:2] < hi)
    pressure = foot_pressure(twin)
    assert pressure.forces.shape == (8,)
    assert float(np.sum(pressure.forces)) == pytest.approx(SPEC.total_mass * SPEC.gravity,
                                                           rel=1e-4)
    cop = measured_cop(twin)
    np.testing.assert_allclose(cop, _contact_cop(twin), atol=1e-9)
    np.testing.assert_allclose(cop, com[:2], atol=5e-4)


def test_center_of_pressure() -> None:
    # exact weighted means (round-off, 1e-15); z ignored; bad input named
    square = np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.5], [-1.0, -1.0, 0.0]])
    np.testing.assert_allclose(center_of_pressure(square, [1.0, 1.0, 1.0, 1.0]), [0.0, 0.0],
                               atol=1e-15)
    np.testing.assert_allclose(center_of_pressure(square, [3.0, 1.0, 0.0, 0.0]), [1.0, 0.5],
                               atol=1e-15)
    np.testing.assert_allclose(center_of_pressure(square[:, :2], [0.0, 0.0, 2.0, 2.0]),
                               [-1.0, 0.0], atol=1e-15)
    with pytest.raises(BoundsError, match="no contact force"):
        center_of_pressure(square, np.zeros(4))
    with pytest.raises(BoundsError, match=">= 0"):
        center_of_pressure(square, [1.0, -1.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"forces must have shape \(4,\), got shape \(2,\)"):
        center_of_pressure(square, [1.0, 1.0])
    with pytest.raises(ShapeError, match=r"points \(k, 2\) or \(k, 3\) must have shape \(4, 3\), "
                                         r"got shape \(4, 4\)"):
        center_of_pressure(np.zeros((4, 4)), np.ones(4))


def test_no_cop_in_the_air() -> None:
    twin = TreeTwin.from_spec(SPEC)
    qpos = twin.neutral()
    qpos[2] = 1.0
    twin.set_state(qpos)
    with pytest.raises(BoundsError, match="no contact force"):
        measured_cop(twin)
