"""The twin's ``joint_limits`` option: URDF ranges as MuJoCo limit constraints, or not at all.

A limited twin stops a joint at its range (up to the penetration of MuJoCo's soft constraint);
an unlimited twin (the tasks' setting: a range is a fall condition there) passes through the
range and stays equal to the symbolic model, which has no limit forces.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel

#: arm3 shoulder at 2.6 rad moving at 4 rad/s towards its 2.8 rad limit (gravity pulls it there).
ARM_X0 = np.array([2.6, 0.0, 0.0, 4.0, 0.0, 0.0])


def _model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    out = {}
    for name in dir(model):
        if name.startswith("_"):
            continue
        value = getattr(model, name)
        if isinstance(value, np.ndarray):
            out[name] = np.array(value)
    return out


@pytest.mark.parametrize("name", robot_names())
def test_option_changes_only_the_limited_flags(name: str) -> None:
    spec = robot_spec(name)
    limited = MujocoTwin.from_spec(spec, dt=0.01, integrator="rk4")
    free = MujocoTwin.from_spec(spec, dt=0.01, integrator="rk4", joint_limits=False)
    lo, _ = spec.joint_limits
    ranged = tuple(j for j, lim in zip(spec.joint_names, np.isfinite(lo), strict=True) if lim)
    assert limited.limited_joints == ranged
    assert free.limited_joints == ()
    np.testing.assert_array_equal(free.model.jnt_limited, 0)
    a, b = _model_arrays(limited.model), _model_arrays(free.model)
    assert a.keys() == b.keys()
    for key in a:
        if key != "jnt_limited":  # everything else, ranges included, exactly equal
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    from_urdf = MujocoTwin.from_urdf(spec.to_urdf(), dt=0.01, gravity=spec.gravity,
                                     joint_limits=False)
    assert from_urdf.limited_joints == ()
    if ranged:
        assert 'limited="false"' in free.xml_text()


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_limited_twin_stops_at_the_range(integrator: str) -> None:
    spec = robot_spec("arm3")  # ranges +-2.8 rad on every joint
    twin = MujocoTwin.from_spec(spec, dt=0.005, integrator=integrator)
    states = twin.rollout(ARM_X0, np.zeros((80, twin.n_u)))
    q0 = states[:, 0]
    # MuJoCo's limit is a soft constraint (default solref: 0.02 s time constant): at 4 rad/s the
    # shoulder penetrates the range by 0.03 rad (measured), then rests on the limit.
    assert np.max(q0) < 2.8 + 0.05
    assert abs(q0[-1] - 2.8) < 0.02
    assert abs(states[-1, 3]) < 0.1  # stopped [rad/s]
    free = MujocoTwin.from_spec(spec, dt=0.005, integrator=integrator, joint_limits=False)
    passed = free.rollout(ARM_X0, np.zeros((80, twin.n_u)))
    assert np.max(passed[:, 0]) > 2.8 + 0.5  # the same motion without the stop goes on


@pytest.mark.parametrize(("integrator", "symbolic"),
                         [("euler", "semi_implicit_euler"), ("rk4", "rk4")])
@pytest.mark.parametrize(("name", "x0"), [
    ("arm3", ARM_X0),
    ("balancer2", np.array([0.3, 0.5, 3.0, 0.0])),  # ankle through its 0.4 rad limit
])
def test_unlimited_twin_equals_the_symbolic_model_through_the_range(
    name: str, x0: np.ndarray, integrator: str, symbolic: str
) -> None:
    spec = robot_spec(name)
    dt, steps = 0.005, 60
    twin = MujocoTwin.from_spec(spec, dt=dt, integrator=integrator, joint_limits=False)
    dyn = SymbolicModel.from_spec(spec).discrete(dt, symbolic)
    rng = np.random.default_rng(31)
    u = rng.uniform(-0.2, 0.2, (steps, twin.n_u)) * spec.torque_limits
    states = twin.rollout(x0, u)
    ref = [x0]
    for t in range(steps):
        ref.append(dyn.step(ref[-1], u[t]))
    lo, hi = spec.joint_limits
    q = states[:, : spec.n_joints]
    assert np.any(q > hi + 0.3) or np.any(q < lo - 0.3)  # well outside a range
    # the same discrete map from the same URDF: round-off only (measured ~3e-15)
    np.testing.assert_allclose(states, np.array(ref), rtol=0, atol=1e-10)


def test_forward_dynamics_outside_the_range() -> None:
    spec = robot_spec("balancer4")
    pin_model = PinocchioModel.from_spec(spec)
    limited = MujocoTwin.from_spec(spec, dt=0.01)
    free = MujocoTwin.from_spec(spec, dt=0.01, joint_limits=False)
    lo, hi = spec.joint_limits
    rng = np.random.default_rng(32)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        j = int(rng.integers(spec.n_joints))
        q[j] = hi[j] + 0.2  # one joint 0.2 rad beyond its upper limit
        qd = rng.normal(0.0, 1.0, spec.n_joints)
        tau = rng.uniform(-50.0, 50.0, spec.n_joints)
        ref = pin_model.forward_dynamics(q, qd, tau)
        # M^-1 (tau - b) with no limit force; tol 1e-9 as in the cross-checks
        np.testing.assert_allclose(free.forward_dynamics(q, qd, tau), ref, rtol=1e-9, atol=1e-9)
        # the limited twin pushes the joint back into its range (qdd_j lower by > 1 rad/s^2)
        assert limited.forward_dynamics(q, qd, tau)[j] < ref[j] - 1.0
