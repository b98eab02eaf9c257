"""Pinocchio model against closed-form planar-chain kinematics/dynamics and the thesis pendulum."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ModelError, NonFiniteError, ShapeError, UnknownNameError
from ocskills.numeric.pinocchio_model import PinocchioModel, revolute_urdf_text
from ocskills.robots.catalog import random_parameters, robot_names, robot_spec
from ocskills.robots.chain_spec import PlanarChainSpec


def random_specs() -> list[PlanarChainSpec]:
    """Every robot, plus two random parameter sets of each (lengths [0.3, 1.5] m, masses
    [0.5, 50] kg), seeded."""
    rng = np.random.default_rng(20261214)
    out = []
    for name in robot_names():
        spec = robot_spec(name)
        out.append(spec)
        for _ in range(2):
            out.append(random_parameters(spec, rng))
    return out


SPECS = random_specs()
IDS = [f"{s.name}-{i % 3}" for i, s in enumerate(SPECS)]


def random_q(spec: PlanarChainSpec, rng: np.random.Generator) -> np.ndarray:
    lo, hi = spec.joint_limits
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    return rng.uniform(lo, hi)


def planar_model(spec: PlanarChainSpec,
                 q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
    """Closed-form kinematics of the chain: joint positions p_i, link CoMs c_i, tips, and the
    mass matrix M = sum_i m_i Jc_i^T Jc_i + I_i 1_i 1_i^T (rotation axis a = (0, axis, 0))."""
    s, n = spec.axis, spec.n_joints
    a = np.array([0.0, float(s), 0.0])
    p = np.array([0.0, 0.0, spec.base_height])
    phi = 0.0
    joints, coms, tips = [], [], []
    for link, qi in zip(spec.links, q, strict=True):
        phi += qi
        u = link.direction * np.array([s * np.sin(phi), 0.0, np.cos(phi)])
        joints.append(p.copy())
        coms.append(p + link.com * u)
        p = p + link.length * u
        tips.append(p.copy())
    m = np.zeros((n, n))
    com_jac = np.zeros((3, n))
    for i, link in enumerate(spec.links):
        jc = np.zeros((3, n))
        for j in range(i + 1):
            jc[:, j] = np.cross(a, coms[i] - joints[j])
        ones = np.zeros(n)
        ones[: i + 1] = 1.0
        m += link.mass * jc.T @ jc + link.inertia * np.outer(ones, ones)
        com_jac += link.mass * jc / spec.total_mass
    com = np.asarray(sum(link.mass * c for link, c in zip(spec.links, coms, strict=True)))
    com = com / spec.total_mass
    return m, com, com_jac, tips


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_matches_closed_form_planar_chain(spec: PlanarChainSpec) -> None:
    model = PinocchioModel.from_spec(spec)
    assert model.n_joints == spec.n_joints
    assert model.joint_names == spec.joint_names
    np.testing.assert_array_equal(model.actuation_matrix, spec.actuation_matrix)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = random_q(spec, rng)
        m, com, com_jac, tips = planar_model(spec, q)
        # tolerance: 1e-9 relative + 1e-9 absolute (masses up to 50 kg, M entries up to ~1e2)
        np.testing.assert_allclose(model.mass_matrix(q), m, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(model.com(q), com, atol=1e-12)
        np.testing.assert_allclose(model.com_jacobian(q), com_jac, atol=1e-12)
        for i, tip in enumerate(tips):
            np.testing.assert_allclose(model.frame_position(spec.tip_frame(i), q), tip,
                                       atol=1e-12)


@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_dynamics_are_consistent(spec: PlanarChainSpec) -> None:
    model = PinocchioModel.from_spec(spec)
    rng = np.random.default_rng(2)
    n = spec.n_joints
    for _ in range(5):
        q, qd, tau = random_q(spec, rng), rng.normal(0, 2, n), rng.normal(0, 10, n)
        m = model.mass_matrix(q)
        np.testing.assert_array_equal(m, m.T)
        assert np.all(np.linalg.eigvalsh(m) > 0)
        b = model.bias(q, qd)
        # rnea with zero acceleration is the bias; with zero velocity, the gravity torque
        np.testing.assert_allclose(model.inverse_dynamics(q, qd, np.zeros(n)), b, atol=1e-10)
        np.testing.assert_allclose(model.inverse_dynamics(q, np.zeros(n), np.zeros(n)),
                                   model.gravity_torque(q), atol=1e-10)
        qdd = model.forward_dynamics(q, qd, tau)
        # M qdd + b = tau  (relative 1e-9: torques up to ~1e3 Nm)
        np.testing.assert_allclose(m @ qdd + b, tau, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(model.inverse_dynamics(q, qd, qdd), tau, rtol=1e-9,
                                   atol=1e-9)


@pytest.mark.parametrize("spec", SPECS[::3], ids=IDS[::3])
def test_jacobians_against_finite_differences(spec: PlanarChainSpec) -> None:
    model = PinocchioModel.from_spec(spec)
    rng = np.random.default_rng(3)
    q = random_q(spec, rng)
    h = 1e-6
    frame = spec.tip_frame(spec.n_joints - 1)
    fd_com = np.zeros((3, spec.n_joints))
    fd_tip = np.zeros((3, spec.n_joints))
    for j in range(spec.n_joints):
        e = np.zeros(spec.n_joints)
        e[j] = h
        fd_com[:, j] = (model.com(q + e) - model.com(q - e)) / (2 * h)
        fd_tip[:, j] = (model.frame_position(frame, q + e) - model.frame_position(frame, q - e)) \
            / (2 * h)
    np.testing.assert_allclose(model.com_jacobian(q), fd_com, atol=1e-6)  # tol 1e-6
    np.testing.assert_allclose(model.frame_jacobian(frame, q), fd_tip, atol=1e-6)  # tol 1e-6


def test_thesis_pendulum_equation() -> None:
    # ch. 4.5.1: 0.5 m l^2 th'' = m g sin(th) + u with m = 1 kg, l = 1 m; th = 0 upright.
    spec = robot_spec("pendulum")
    model = PinocchioModel.from_spec(spec)
    rng = np.random.default_rng(4)
    m, length, g = 1.0, 1.0, spec.gravity
    for th, thd, u in zip(rng.uniform(-np.pi, np.pi, 20), rng.normal(0, 3, 20),
                          rng.uniform(-5, 5, 20), strict=True):
        qdd = model.forward_dynamics([th], [thd], spec.actuation_matrix @ [u])[0]
        expected = (m * g * np.sin(th) + u) / (0.5 * m * length**2)
        # the point-mass inertia 1e-9 kg m^2 perturbs the 0.5 kg m^2 by 2e-9 relative
        assert qdd == pytest.approx(expected, rel=1e-8, abs=1e-8)
    # sign convention: a small positive angle falls further (gravity destabilizes upright),
    # and tilts the link backwards (towards -x)
    assert model.forward_dynamics([0.1], [0.0], [0.0])[0] > 0
    assert model.frame_position("link_tip", [0.1])[0] < 0
    np.testing.assert_allclose(model.frame_position("link_tip", [0.0]), [0, 0, 2.5], atol=1e-15)


def test_gravity_is_set_from_the_spec() -> None:
    spec = robot_spec("pendulum")
    moon = PinocchioModel.from_urdf(spec.to_urdf(), gravity=1.62)
    assert moon.forward_dynamics([0.5], [0.0], [0.0])[0] == pytest.approx(
        1.62 * np.sin(0.5) / 0.5, rel=1e-8)


def test_continuous_joints_become_one_dof() -> None:
    text = revolute_urdf_text(robot_spec("acrobot").to_urdf())
    assert "continuous" not in text
    model = PinocchioModel.from_urdf(robot_spec("acrobot").to_urdf())
    assert (model.model.nq, model.model.nv) == (2, 2)
    assert model.actuated_joints == (1,)  # elbow only: the shoulder has effort 0
    np.testing.assert_array_equal(model.torque_limits, [5.0])
    # q is the plain angle: a full turn gives the same mass matrix
    np.testing.assert_allclose(model.mass_matrix([0.3, 2 * np.pi + 0.2]),
                               model.mass_matrix([0.3, 0.2]), atol=1e-12)


def test_bad_inputs_raise_package_errors() -> None:
    model = PinocchioModel.from_spec(robot_spec("arm3"))
    with pytest.raises(ShapeError, match=r"q must have shape \(3,\)"):
        model.mass_matrix(np.zeros(2))
    with pytest.raises(ShapeError, match=r"q must have shape \(3,\), got shape \(3, 1\)"):
        model.bias(np.zeros((3, 1)), np.zeros(3))
    with pytest.raises(NonFiniteError,
                       match=r"q must be finite \(no NaN or inf\), found non-finite entries at"):
        model.forward_dynamics([0.0, np.nan, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(NonFiniteError,
                       match=r"q must be finite \(no NaN or inf\), found non-finite entries at"):
        model.com([0.0, np.inf, 0.0])
    with pytest.raises(UnknownNameError, match="valid frame names: .*link3_tip"):
        model.frame_position("hand", np.zeros(3))
    with pytest.raises(UnknownNameError, match=r"unknown joint"):
        PinocchioModel.from_urdf(robot_spec("arm3").to_urdf(), actuated=["elbow"])
    with pytest.raises(ModelError, match="malformed URDF"):
        PinocchioModel.from_urdf("<robot><link name='a'></robot>")
