"""MuJoCo twin against Pinocchio, both loaded from the same URDF, on seeded random states.

Tolerance everywhere: 1e-9 absolute plus 1e-9 relative (``assert_allclose(rtol=1e-9,
atol=1e-9)``); the relative part matters only for bias forces and accelerations of the heavy
random-parameter robots (up to ~1e3 Nm).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import random_parameters, robot_names, robot_spec
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.sim.twin import MujocoTwin

RTOL = ATOL = 1e-9


def specs() -> list[PlanarChainSpec]:
    """Every robot and two seeded random parameter sets of each (lengths [0.3, 1.5] m,
    masses [0.5, 50] kg)."""
    rng = np.random.default_rng(7)
    out = []
    for name in robot_names():
        spec = robot_spec(name)
        out.append(spec)
        for _ in range(2):
            out.append(random_parameters(spec, rng))
    return out


SPECS = specs()
IDS = [f"{s.name}-{i % 3}" for i, s in enumerate(SPECS)]


def random_state(spec: PlanarChainSpec, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """q strictly inside the joint ranges (MuJoCo's limit constraints stay inactive)."""
    lo, hi = spec.joint_limits
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    margin = 0.02 * (hi - lo)
    q = rng.uniform(lo + margin, hi - margin)
    qd = rng.normal(0.0, 2.0, spec.n_joints)
    tau = rng.uniform(-1.0, 1.0, spec.n_joints) * np.maximum(
        [link.effort for link in spec.links], 5.0)
    return q, qd, tau


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_dynamics_and_kinematics_agree(spec: PlanarChainSpec) -> None:
    pin_model = PinocchioModel.from_spec(spec)
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    assert twin.joint_names == pin_model.joint_names == spec.joint_names
    np.testing.assert_array_equal(twin.actuation_matrix, spec.actuation_matrix)
    rng = np.random.default_rng(11)
    for _ in range(8):
        q, qd, tau = random_state(spec, rng)
        np.testing.assert_allclose(twin.mass_matrix(q), pin_model.mass_matrix(q),
                                   rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(twin.bias(q, qd), pin_model.bias(q, qd), rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(twin.forward_dynamics(q, qd, tau),
                                   pin_model.forward_dynamics(q, qd, tau), rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(twin.com(q), pin_model.com(q), rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(twin.com_jacobian(q), pin_model.com_jacobian(q),
                                   rtol=RTOL, atol=ATOL)
        for i in range(spec.n_joints):
            tip = spec.tip_frame(i)
            np.testing.assert_allclose(twin.frame_position(tip, q),
                                       pin_model.frame_position(tip, q), rtol=RTOL, atol=ATOL)
            np.testing.assert_allclose(twin.frame_jacobian(tip, q),
                                       pin_model.frame_jacobian(tip, q), rtol=RTOL, atol=ATOL)
            link = spec.links[i].name  # body origin = joint position
            np.testing.assert_allclose(twin.frame_position(link, q),
                                       pin_model.frame_position(link, q), rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_euler_step_matches_pinocchio(spec: PlanarChainSpec) -> None:
    # MuJoCo's Euler is semi-implicit: qd' = qd + dt qdd, q' = q + dt qd'.
    dt = 0.005
    pin_model = PinocchioModel.from_spec(spec)
    twin = MujocoTwin.from_spec(spec, dt=dt, integrator="euler")
    s = spec.actuation_matrix
    rng = np.random.default_rng(12)
    for _ in range(5):
        q, qd, _ = random_state(spec, rng)
        u = rng.uniform(-1, 1, twin.n_u) * spec.torque_limits
        twin.set_state(np.concatenate([q, qd]))
        x1 = twin.step(u)
        qd1 = qd + dt * pin_model.forward_dynamics(q, qd, s @ u)
        np.testing.assert_allclose(x1, np.concatenate([q + dt * qd1, qd1]), rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("name", robot_names())
def test_rk4_step_matches_pinocchio(name: str) -> None:
    # MuJoCo's RK4 is classic Runge-Kutta 4 on xdot = [qd, qdd] with u held constant.
    spec = robot_spec(name)
    dt = 0.01
    pin_model = PinocchioModel.from_spec(spec)
    twin = MujocoTwin.from_spec(spec, dt=dt, integrator="rk4")
    rng = np.random.default_rng(13)
    q, qd, _ = random_state(spec, rng)
    u = rng.uniform(-1, 1, twin.n_u) * spec.torque_limits
    x = np.concatenate([q, qd])
    f = lambda y: pin_model.state_derivative(y, u)  # noqa: E731
    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    twin.set_state(x)
    np.testing.assert_allclose(twin.step(u), x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4),
                               rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("spec", SPECS[::3], ids=IDS[::3])
def test_twin_com_jacobian_against_finite_differences(spec: PlanarChainSpec) -> None:
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    q, _, _ = random_state(spec, np.random.default_rng(14))
    h = 1e-6
    fd = np.zeros((3, spec.n_joints))
    for j in range(spec.n_joints):
        e = np.zeros(spec.n_joints)
        e[j] = h
        fd[:, j] = (twin.com(q + e) - twin.com(q - e)) / (2 * h)
    np.testing.assert_allclose(twin.com_jacobian(q), fd, atol=1e-6)  # tol 1e-6


@pytest.mark.parametrize("name", robot_names())
def test_sensors_match_queries(name: str) -> None:
    spec = robot_spec(name)
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    q, qd, _ = random_state(spec, np.random.default_rng(15))
    twin.set_state(np.concatenate([q, qd]))
    readings = twin.sensors()
    for i, joint in enumerate(spec.joint_names):
        assert readings[f"{joint}_pos"][0] == pytest.approx(q[i], abs=1e-15)
        assert readings[f"{joint}_vel"][0] == pytest.approx(qd[i], abs=1e-15)
    np.testing.assert_allclose(readings["com"], twin.com(q), atol=1e-12)  # tol 1e-12
    for i in range(spec.n_joints):
        tip = spec.tip_frame(i)
        np.testing.assert_allclose(readings[f"{tip}_pos"], twin.frame_position(tip, q),
                                   atol=1e-12)
