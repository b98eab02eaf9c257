"""The HOAP-2-like humanoid in MuJoCo: model layout, standing on the floor, centre of pressure."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ocskills.robots.hoap2 import hoap2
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
