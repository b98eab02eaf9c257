"""Rigid-body dynamics: closed forms, identities of mechanics and finite differences.

Every built-in robot is checked at its own parameters and at random lengths in [0.3, 1.5] m and
masses in [0.5, 50] kg, plus a branched tree with prismatic, continuous and fixed joints, rotated
frames and inertias, and mass welded to the base and to a moving body.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import casadi as ca
import numpy as np
import pytest

from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.symbolic import rigid_body as rb
from ocskills.symbolic.model import SymbolicModel

TREE_URDF = """<robot name="tree">
  <link name="base"><inertial><mass value="3"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="a"><inertial><origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.5"/><mass value="1.5"/>
    <inertia ixx="0.05" iyy="0.04" izz="0.03" ixy="0.001" ixz="-0.002" iyz="0.003"/>
  </inertial></link>
  <link name="b"><inertial><origin xyz="0.0 0.1 -0.2"/><mass value="0.7"/>
    <inertia ixx="0.02" iyy="0.03" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.2 0 0" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.1" iyy="0.2" izz="0.15" ixy="0" ixz="0.01" iyz="0"/></inertial></link>
  <link name="welded"><inertial><origin xyz="0.05 0.05 0.05"/><mass value="0.4"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="d"><inertial><origin xyz="0 0 0.1"/><mass value="0.9"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.5" rpy="0.2 0.1 -0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.3 0 0.1" rpy="0 0.4 0"/><axis xyz="1 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="1"/></joint>
  <joint name="fw" type="fixed"><parent link="a"/><child link="welded"/>
    <origin xyz="0 0.3 0" rpy="0.5 0.5 0.5"/></joint>
  <joint name="j3" type="continuous"><parent link="welded"/><child link="c"/>
    <origin xyz="0.1 0.1 0.1" rpy="-0.3 0.2 0.1"/><axis xyz="0.3 -0.5 0.8"/>
    <limit effort="5" velocity="1"/></joint>
  <joint name="j4" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0.2 0 0" rpy="0 0 1.0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="3" velocity="1"/></joint>
  <joint name="ft" type="fixed"><parent link="d"/><child link="tip"/>
    <origin xyz="0 0 0.3"/></joint>
</robot>
"""


# a universal joint (two revolute joints through a massless, inertia-free dummy link), then a
# pendulum whose own joint is prismatic
UNIVERSAL_URDF = """<robot name="universal">
  <link name="base"/><link name="dummy"/>
  <link name="rod"><inertial><origin xyz="0 0 -0.4"/><mass value="2"/>
    <inertia ixx="0.03" iyy="0.03" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="slider"><inertial><origin xyz="0.05 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.002" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="ux" type="continuous"><parent link="base"/><child link="dummy"/>
    <origin xyz="0 0 1"/><axis xyz="1 0 0"/></joint>
  <joint name="uy" type="continuous"><parent link="dummy"/><child link="rod"/>
    <axis xyz="0 1 0"/></joint>
  <joint name="slide" type="prismatic"><parent link="rod"/><child link="slider"/>
    <origin xyz="0 0 -0.8" rpy="0 0.3 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.2" effort="20" velocity="1"/></joint>
</robot>
"""


def _models() -> list[tuple[str, SymbolicModel]]:
    rng = np.random.default_rng(20261214)
    out = []
    for name in robot_names():
        spec = robot_spec(name)
        out.append((name, SymbolicModel.from_spec(spec)))
        for k in range(2):
            lengths = rng.uniform(0.3, 1.5, spec.n_joints)
            masses = rng.uniform(0.5, 50.0, spec.n_joints)
            out.append((f"{name}-random{k}",
                        SymbolicModel.from_spec(spec.with_parameters(lengths, masses))))
    out.append(("tree", SymbolicModel.from_urdf(TREE_URDF)))
    out.append(("universal", SymbolicModel.from_urdf(UNIVERSAL_URDF)))
    return out


MODELS = _models()
IDS = [name for name, _ in MODELS]


def _states(model: SymbolicModel, seed: int, count: int = 3) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2.0, 2.0, (3, model.n_q)) for _ in range(count)]


@pytest.mark.parametrize(("name", "model"), MODELS, ids=IDS)
def test_mass_matrix_symmetric_positive_definite(name: str, model: SymbolicModel) -> None:
    for q, _, _ in _states(model, 1):
        mm = model.mass_matrix(q)
        np.testing.assert_array_equal(mm, mm.T)  # CRBA fills both triangles with one value
        assert np.linalg.eigvalsh(mm).min() > 0.0


@pytest.mark.parametrize(("name", "model"), MODELS, ids=IDS)
def test_forward_and_inverse_dynamics_are_consistent(name: str, model: SymbolicModel) -> None:
    for q, qd, tau in _states(model, 2):
        mm, n = model.mass_matrix(q), model.bias(q, qd)
        qdd = model.forward_dynamics(q, qd, tau)
        scale = 1.0 + np.abs(tau).max() + np.abs(n).max()
        # ABA against a dense solve of M qdd = tau - n and RNEA(q, qd, ABA(tau)) == tau;
        # tolerance 1e-9 relative (condition number of M up to ~1e3 for point masses)
        np.testing.assert_allclose(mm @ qdd + n, tau, atol=1e-9 * scale)
        np.testing.assert_allclose(model.inverse_dynamics(q, qd, qdd), tau, atol=1e-9 * scale)
        # RNEA is linear in qdd with slope M: tau(qdd = e_k) - n = M[:, k]
        eye = np.eye(model.n_q)
        cols = np.stack([model.inverse_dynamics(q, qd, eye[k]) - n for k in range(model.n_q)], 1)
        np.testing.assert_allclose(cols, mm, atol=1e-10 * (1 + np.abs(mm).max()))
        np.testing.assert_allclose(model.bias(q, np.zeros(model.n_q)), model.gravity_torque(q),
                                   atol=1e-12 * scale)


@pytest.mark.parametrize(("name", "model"), MODELS, ids=IDS)
def test_energy_identities(name: str, model: SymbolicModel) -> None:
    """T = 1/2 qd^T M qd, g(q) = dV/dq and the power balance dT/dt = qd^T (tau - g(q))."""
    q, qd, tau = (ca.SX.sym(s, model.n_q) for s in ("q", "qd", "tau"))
    kin, pot = model.energy_fn(q, qd)
    qdd = model.joint_forward_dynamics_fn(q, qd, tau)
    kin_dot = ca.jtimes(kin, ca.vertcat(q, qd), ca.vertcat(qd, qdd))
    check = ca.Function("check", [q, qd, tau], [kin_dot, ca.gradient(pot, q)])
    for qv, qdv, tv in _states(model, 3):
        mm = model.mass_matrix(qv)
        t_val = model.kinetic_energy(qv, qdv)
        # tolerance 1e-12 relative: two algebraically equal sums
        assert t_val == pytest.approx(0.5 * qdv @ mm @ qdv, rel=1e-12, abs=1e-12)
        kd, dv = (np.asarray(v).ravel() for v in check(qv, qdv, tv))
        g = model.gravity_torque(qv)
        np.testing.assert_allclose(dv, g, atol=1e-10 * (1 + np.abs(g).max()))
        power = qdv @ (tv - g)
        assert kd[0] == pytest.approx(power, abs=1e-9 * (1 + abs(power) + np.abs(g).max()))


@pytest.mark.parametrize("urdf", [TREE_URDF, UNIVERSAL_URDF], ids=["tree", "universal"])
def test_body_velocities_are_the_time_derivatives_of_the_body_poses(urdf: str) -> None:
    """``v_i = [w_i; v_i]`` in body axes: ``dR_i/dt = R_i [w_i]_x``, ``dp_i/dt = R_i v_i``.

    The derivatives along ``qd`` by central differences of the poses, h = 1e-6 (truncation
    ~1e-12, rounding ~1e-10); tolerance 1e-8. Seed 12. A velocity of the wrong sign (the kinetic
    energy, quadratic in ``v``, cannot see one) or of a wrong joint term fails.
    """
    tree = SymbolicModel.from_urdf(urdf).tree
    qs, qds = ca.SX.sym("q", tree.n), ca.SX.sym("qd", tree.n)
    poses = ca.Function("poses", [qs], [ca.horzcat(r, p) for r, p in rb.body_poses(tree, qs)])
    vels = ca.Function("vels", [qs, qds], rb.body_velocities(tree, qs, qds))
    rng = np.random.default_rng(12)
    h = 1e-6
    for q, qd in (rng.uniform(-2.0, 2.0, (2, tree.n)) for _ in range(3)):
        now, ahead, behind = (poses(q + s * h * qd) for s in (0.0, 1.0, -1.0))
        for i, v in enumerate(vels(q, qd)):
            rot, v = np.asarray(now[i])[:, :3], np.asarray(v).ravel()
            rate = (np.asarray(ahead[i]) - np.asarray(behind[i])) / (2 * h)
            np.testing.assert_allclose(rate[:, :3], rot @ np.asarray(rb.skew(v[:3])), atol=1e-8)
            np.testing.assert_allclose(rate[:, 3], rot @ v[3:], atol=1e-8)


@pytest.mark.parametrize(("name", "model"), MODELS, ids=IDS)
def test_energy_conserved_without_torque(name: str, model: SymbolicModel) -> None:
    """Small-step RK4 (dt = 0.5 ms, 0.3 s) with zero torque: relative energy drift < 1e-6."""
    dyn = model.discrete(5e-4, "rk4")
    rng = np.random.default_rng(4)
    q, qd = rng.uniform(-1.0, 1.0, model.n_q), rng.uniform(-1.0, 1.0, model.n_q)
    x, u = np.concatenate([q, qd]), np.zeros(model.n_u)
    e0 = model.energy(q, qd)
    # energy scale: kinetic energy plus the potential-energy range m g (largest reach)
    zero = np.zeros(model.n_q)
    reach = max(np.linalg.norm(model.frame_position(f, zero) - model.frame_position("base", zero))
                for f in model.frame_names)
    scale = model.kinetic_energy(q, qd) + model.total_mass * model.gravity * reach
    drift = 0.0
    for _ in range(600):
        x = dyn.step(x, u)
        drift = max(drift, abs(model.energy(x[: model.n_q], x[model.n_q:]) - e0))
    assert drift < 1e-6 * scale


def _central_difference(fn: Callable[[np.ndarray], np.ndarray], q: np.ndarray,
                        h: float = 1e-5) -> np.ndarray:
    cols = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = h
        cols.append((fn(q + dq) - fn(q - dq)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize(("name", "model"), MODELS, ids=IDS)
def test_com_and_frame_jacobians_match_finite_differences(name: str, model: SymbolicModel) -> None:
    for q, _, _ in _states(model, 5, count=2):
        # central differences, h = 1e-5: truncation ~1e-10, rounding ~1e-11; tolerance 1e-6
        fd = _central_difference(model.com, q)
        np.testing.assert_allclose(model.com_jacobian(q), fd, atol=1e-6)
        for frame in model.frame_names:
            fd = _central_difference(partial(model.frame_position, frame), q)
            np.testing.assert_allclose(model.frame_jacobian(frame, q), fd, atol=1e-6)


@pytest.mark.parametrize(("name", "model"), MODELS, ids=IDS)
def test_com_is_mass_weighted_mean_of_link_coms(name: str, model: SymbolicModel) -> None:
    q = _states(model, 6, count=1)[0][0]
    qs = ca.SX.sym("q", model.n_q)
    total = np.zeros(3)
    for link in model.urdf.links.values():
        body, _ = model.tree.frames[link.name]
        if body < 0 or link.mass == 0:
            continue
        rot, pos = ca.Function("pose", [qs], list(rb.frame_pose(model.tree, link.name, qs)))(q)
        # the link's own center of mass, through its frame pose
        total += link.mass * (np.asarray(pos).ravel() + np.asarray(rot) @ link.com)
    # tolerance 1e-12 relative: the same sum in another order
    np.testing.assert_allclose(model.com(q), total / model.total_mass, atol=1e-12)


def _spong_mass_matrix(q2: float, m: tuple[float, ...], length: tuple[float, ...],
                       lc: tuple[float, ...], inertia: tuple[float, ...]) -> np.ndarray:
    """Textbook double pendulum (Spong, Hutchinson & Vidyasagar 2006, eq. 7.87), relative q2."""
    m1, m2 = m
    l1 = length[0]
    c1, c2 = lc
    i1, i2 = inertia
    d11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * np.cos(q2)) + i1 + i2
    d12 = m2 * (c2**2 + l1 * c2 * np.cos(q2)) + i2
    d22 = m2 * c2**2 + i2
    return np.array([[d11, d12], [d12, d22]])


@pytest.mark.parametrize("name", [n for n in robot_names() if robot_spec(n).n_joints <= 2])
def test_mass_matrix_closed_form_one_and_two_links(name: str) -> None:
    rng = np.random.default_rng(7)
    base = robot_spec(name)
    specs = [base] + [
        base.with_parameters(rng.uniform(0.3, 1.5, base.n_joints),
                             rng.uniform(0.5, 50.0, base.n_joints))
        for _ in range(3)
    ]
    for spec in specs:
        model = SymbolicModel.from_spec(spec)
        links = spec.links
        for q in rng.uniform(-np.pi, np.pi, (4, spec.n_joints)):
            if spec.n_joints == 1:
                expected = np.array([[links[0].mass * links[0].com**2 + links[0].inertia]])
            else:
                expected = _spong_mass_matrix(
                    float(q[1]), tuple(k.mass for k in links), tuple(k.length for k in links),
                    tuple(k.com for k in links), tuple(k.inertia for k in links),
                )
            # tolerance 1e-12 relative to the largest entry
            np.testing.assert_allclose(model.mass_matrix(q), expected,
                                       atol=1e-12 * np.abs(expected).max())


def test_pendulum_equation_of_chapter_4_5_1() -> None:
    """0.5 m l^2 qdd = m g sin q + u with m = 1 kg, l = 1 m; q = 0 upright and unstable."""
    model = SymbolicModel.from_spec(robot_spec("pendulum"))
    rng = np.random.default_rng(8)
    for q, qd, u in zip(rng.uniform(-np.pi, np.pi, 10), rng.uniform(-3, 3, 10),
                        rng.uniform(-5, 5, 10), strict=True):
        x = np.array([q, qd])
        expected = (1.0 * 9.81 * np.sin(q) + u) / (0.5 * 1.0 * 1.0**2)
        # tolerance 1e-8 relative: the point mass carries a 1e-9 kg m^2 inertia
        np.testing.assert_allclose(model.state_derivative(x, [u]), [qd, expected], rtol=1e-8,
                                   atol=1e-12)
    np.testing.assert_allclose(model.frame_position("link_tip", [0.0]), [0.0, 0.0, 2.5],
                               atol=1e-15)
    assert model.forward_dynamics([1e-3], [0.0], [0.0])[0] > 0  # falls away from upright
    a, _ = model.discrete(0.01).jacobians(np.zeros(2), np.zeros(1))
    assert np.abs(np.linalg.eigvals(a)).max() > 1.0  # unstable equilibrium


def test_builtin_axis_convention() -> None:
    """Default axis -y: a positive angle tilts an upward link backwards (towards -x)."""
    acro = SymbolicModel.from_spec(robot_spec("acrobot"))
    assert acro.frame_position("link1_tip", [0.3, 0.0])[0] < 0
    bal = SymbolicModel.from_spec(robot_spec("balancer2"))  # axis +1: tilts forwards
    assert bal.frame_position("legs_tip", [0.3, 0.0])[0] > 0
    hum = SymbolicModel.from_spec(robot_spec("balancer4"))  # arm hangs down at q = 0
    q0 = np.zeros(4)
    assert hum.frame_position("arm_tip", q0)[2] < hum.frame_position("arm", q0)[2]


def test_fixed_joint_merging_equals_a_locked_moving_joint() -> None:
    """A link welded by a fixed joint behaves like the same link on a joint held at q = 0.

    The unlocked model keeps the link as a separate body, so this checks the merged mass
    properties (parallel-axis terms, rotated inertias) against the tree algorithms themselves.
    """
    merged = SymbolicModel.from_urdf(TREE_URDF)
    unlocked_urdf = TREE_URDF.replace(
        '<joint name="fw" type="fixed">',
        '<joint name="fw" type="revolute"><axis xyz="0.6 0 0.8"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/>',
    )
    unlocked = SymbolicModel.from_urdf(unlocked_urdf)
    keep = [unlocked.joint_names.index(j) for j in merged.joint_names]
    assert unlocked.n_q == merged.n_q + 1
    rng = np.random.default_rng(9)
    for q, qd, qdd in (rng.uniform(-2, 2, (3, merged.n_q)) for _ in range(3)):
        qe, qde, qdde = (np.zeros(unlocked.n_q) for _ in range(3))
        qe[keep], qde[keep], qdde[keep] = q, qd, qdd
        # tolerance 1e-12: the same physics through different body decompositions
        np.testing.assert_allclose(unlocked.mass_matrix(qe)[np.ix_(keep, keep)],
                                   merged.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(unlocked.inverse_dynamics(qe, qde, qdde)[keep],
                                   merged.inverse_dynamics(q, qd, qdd), atol=1e-11)
        np.testing.assert_allclose(unlocked.com(qe), merged.com(q), atol=1e-14)
        assert unlocked.energy(qe, qde) == pytest.approx(merged.energy(q, qd), rel=1e-13)


@pytest.mark.parametrize("gravity", [9.81, 3.7])
def test_branched_tree_matches_pinocchio(gravity: float) -> None:
    """The tree (prismatic, continuous and fixed joints, rotated inertias) against Pinocchio.

    Pinocchio orders sibling branches by name, so joints are compared through their names.
    Seed 10; tolerance 1e-12 relative to the largest entry (measured gaps 1e-16 .. 1e-14).
    """
    sym = SymbolicModel.from_urdf(TREE_URDF, gravity=gravity)
    pin = PinocchioModel.from_urdf(TREE_URDF, gravity=gravity)
    perm = [sym.joint_names.index(j) for j in pin.joint_names]
    assert sorted(perm) == list(range(sym.n_q))

    def close(a: np.ndarray, b: np.ndarray) -> None:
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * (1.0 + np.abs(b).max()))

    rng = np.random.default_rng(10)
    for q, qd, qdd in (rng.uniform(-2.0, 2.0, (3, sym.n_q)) for _ in range(3)):
        qp, qdp, qddp = q[perm], qd[perm], qdd[perm]
        mm = pin.mass_matrix(qp)
        close(sym.mass_matrix(q)[np.ix_(perm, perm)], mm)
        close(sym.bias(q, qd)[perm], pin.bias(qp, qdp))
        close(sym.gravity_torque(q)[perm], pin.gravity_torque(qp))
        tau = pin.inverse_dynamics(qp, qdp, qddp)
        close(sym.inverse_dynamics(q, qd, qdd)[perm], tau)
        tau_sym = np.empty(sym.n_q)
        tau_sym[perm] = tau
        close(sym.forward_dynamics(q, qd, tau_sym)[perm], qddp)
        close(sym.com(q), pin.com(qp))
        close(sym.com_jacobian(q)[:, perm], pin.com_jacobian(qp))
        for frame in sym.frame_names:
            close(sym.frame_position(frame, q), pin.frame_position(frame, qp))
            close(sym.frame_jacobian(frame, q)[:, perm], pin.frame_jacobian(frame, qp))
        kin = 0.5 * qdp @ mm @ qdp
        assert sym.kinetic_energy(q, qd) == pytest.approx(kin, rel=1e-12, abs=1e-12)
        pot = sym.total_mass * gravity * pin.com(qp)[2]
        assert sym.potential_energy(q) == pytest.approx(pot, rel=1e-12, abs=1e-12)
        assert sym.energy(q, qd) == pytest.approx(kin + pot, rel=1e-12, abs=1e-12)
