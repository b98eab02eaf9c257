r"""Rigid-body dynamics of a fixed-base kinematic tree as CasADi SX expressions.

Notation (Featherstone 2008, *Rigid Body Dynamics Algorithms*, Springer,
doi:10.1007/978-1-4899-7560-7, ch. 2 and 5-7): bodies ``i = 0..n-1`` in topological order, one
per moving joint, with parent ``lambda(i)`` (``-1`` is the fixed base). Spatial vectors are
``[angular; linear]`` in body coordinates: a motion ``v = [w; v_O]`` and a force ``f = [n_O; f]``.
The Plücker transform from frame A to frame B, where B has rotation ``R`` and origin ``p`` in A,
is

.. math:: {}^B X_A = \begin{bmatrix} R^T & 0 \\ -R^T [p]_\times & R^T \end{bmatrix},

and forces transform with ``X^{-T}``, i.e. ``{}^A X_B^* = ({}^B X_A)^T`` (eq. 2.25). The motion
subspace of joint ``i`` is ``S_i = [a_i; 0]`` (revolute, unit axis ``a_i``) or ``[0; a_i]``
(prismatic). The spatial inertia of a body of mass ``m``, center of mass ``c`` and rotational
inertia ``I_c`` about the center of mass (eq. 2.63) is

.. math:: I = \begin{bmatrix} I_c + m [c]_\times [c]_\times^T & m [c]_\times \\
          m [c]_\times^T & m 1 \end{bmatrix}.

Equations of motion: ``M(q) qdd + n(q, qd) = tau`` with the bias ``n = C(q, qd) qd + g(q)``.
Gravity ``g_vec`` (3,) [m/s^2] enters as a fictitious base acceleration ``a_0 = -[0; g_vec]``.

Links attached by fixed joints are merged into the moving body they are welded to (their mass
properties are added; their frames are kept). Mass welded to the fixed base does not move and is
left out of the dynamics and of the center of mass (as in Pinocchio).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocskills.core.exceptions import ModelError
from ocskills.core.shapes import FloatArray
from ocskills.robots.urdf import UrdfTree, rpy_matrix

SX = ca.SX
Pose = tuple[SX, SX]  # (R (3, 3), p (3,)): rotation and origin of a frame in its reference frame


@dataclass(frozen=True, eq=False)
class BodyTree:
    """A fixed-base rigid-body tree with numeric parameters (one body per moving joint).

    Attributes
    ----------
    joint_names : tuple of str
        Moving joints, the order of ``q``.
    joint_types : tuple of str
        ``"revolute"`` (URDF revolute or continuous) or ``"prismatic"``.
    parents : tuple of int
        ``lambda(i)``: parent body index, ``-1`` for the fixed base; ``parents[i] < i``.
    tree_poses : tuple of ndarray, each shape (4, 4)
        Homogeneous pose of joint frame ``i`` in its parent body frame (Featherstone's
        ``X_T``); at ``q_i = 0`` body ``i`` coincides with its joint frame.
    axes : tuple of ndarray, each shape (3,)
        Unit joint axes in the joint frame.
    masses : tuple of float
        Body masses [kg] (merged over welded links).
    coms : tuple of ndarray, each shape (3,)
        Centers of mass in the body frame [m].
    inertias : tuple of ndarray, each shape (3, 3)
        Rotational inertia about the center of mass, body axes [kg m^2].
    frames : dict of str to (int, ndarray (4, 4))
        Every link and joint name mapped to the body it is fixed to (``-1`` = base) and its
        constant pose in that body's frame. A joint's frame is its child link's frame.
    """

    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    parents: tuple[int, ...]
    tree_poses: tuple[FloatArray, ...]
    axes: tuple[FloatArray, ...]
    masses: tuple[float, ...]
    coms: tuple[FloatArray, ...]
    inertias: tuple[FloatArray, ...]
    frames: dict[str, tuple[int, FloatArray]]

    @property
    def n(self) -> int:
        """Number of moving joints (= bodies)."""
        return len(self.joint_names)

    @property
    def total_mass(self) -> float:
        """Mass of the moving bodies [kg]."""
        return float(sum(self.masses))


def _homogeneous(rot: FloatArray, pos: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot, pos
    return out


def _steiner(c: FloatArray) -> FloatArray:
    """``c^T c 1 - c c^T``: parallel-axis term per unit mass (3, 3)."""
    return np.asarray(c @ c * np.eye(3) - np.outer(c, c))


def body_tree(urdf: UrdfTree) -> BodyTree:
    """Build the :class:`BodyTree` of a parsed URDF, merging links welded by fixed joints.

    Raises
    ------
    ModelError
        If the URDF has no moving joint, or a joint moves neither mass nor inertia.
    """
    # link name -> (body index, pose of the link frame in the body frame)
    where: dict[str, tuple[int, FloatArray]] = {urdf.root: (-1, np.eye(4))}
    names: list[str] = []
    types: list[str] = []
    parents: list[int] = []
    poses: list[FloatArray] = []
    axes: list[FloatArray] = []
    for joint in urdf.joints:
        body, t_body_parent = where[joint.parent]
        t_body_joint = t_body_parent @ _homogeneous(rpy_matrix(joint.rpy), joint.xyz)
        if joint.moving:
            where[joint.child] = (len(names), np.eye(4))
            names.append(joint.name)
            types.append("prismatic" if joint.type == "prismatic" else "revolute")
            parents.append(body)
            poses.append(t_body_joint)
            axes.append(np.asarray(joint.axis, dtype=float))
        else:
            where[joint.child] = (body, t_body_joint)
    if not names:
        raise ModelError(f"robot {urdf.name!r} has no moving joint")
    n = len(names)
    mass, first, second = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for link_name, (body, t_link) in where.items():
        link = urdf.links[link_name]
        if body < 0 or (link.mass == 0.0 and not np.any(link.inertia)):
            continue
        rot, pos = t_link[:3, :3], t_link[:3, 3]
        c = rot @ link.com + pos
        # accumulate the mass, first moment and inertia about the body origin
        mass[body] += link.mass
        first[body] += link.mass * c
        second[body] += rot @ link.inertia @ rot.T + link.mass * _steiner(c)
    # a joint must move some mass or inertia, else M(q) has a zero row (a massless
    # intermediate body with massive descendants is fine)
    moved = np.array([mass[i] > 0.0 or bool(np.any(second[i])) for i in range(n)])
    for i in reversed(range(n)):
        if parents[i] >= 0:
            moved[parents[i]] |= moved[i]
    for i in range(n):
        if not moved[i]:
            raise ModelError(
                f"robot {urdf.name!r}: joint {names[i]!r} moves no mass (its child link and all "
                "links beyond it have no <inertial> mass or inertia), so M(q) is singular"
            )
    coms: list[FloatArray] = []
    inertias: list[FloatArray] = []
    for i in range(n):
        c = first[i] / mass[i] if mass[i] > 0.0 else np.zeros(3)
        coms.append(c)
        inertias.append(second[i] - mass[i] * _steiner(c))
    frames = dict(where)
    for joint in urdf.joints:
        frames.setdefault(joint.name, where[joint.child])
    return BodyTree(
        tuple(names), tuple(types), tuple(parents), tuple(poses), tuple(axes),
        tuple(float(m) for m in mass), tuple(coms), tuple(inertias), frames,
    )


# -- spatial algebra (Featherstone ch. 2) ---------------------------------------------------
def skew(v: SX | FloatArray) -> SX:
    """``[v]_x`` (3, 3) with ``[v]_x w = v x w``."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0)
    )


def plucker(rot: SX, pos: SX) -> SX:
    """``{}^B X_A`` (6, 6) for frame B with rotation ``rot`` and origin ``pos`` in frame A."""
    e = rot.T
    return ca.vertcat(ca.horzcat(e, SX.zeros(3, 3)), ca.horzcat(-e @ skew(pos), e))


def crm(v: SX) -> SX:
    """Motion cross product ``v x`` (6, 6) (eq. 2.31)."""
    w, lin = skew(v[:3]), skew(v[3:])
    return ca.vertcat(ca.horzcat(w, SX.zeros(3, 3)), ca.horzcat(lin, w))


def crf(v: SX) -> SX:
    """Force cross product ``v x* = -(v x)^T`` (6, 6) (eq. 2.32)."""
    return -crm(v).T


def spatial_inertia(mass: float, com: FloatArray, inertia: FloatArray) -> FloatArray:
    """Spatial inertia (6, 6) at the body origin from ``m``, ``c`` and ``I_c`` (eq. 2.63)."""
    cx = np.array([[0.0, -com[2], com[1]], [com[2], 0.0, -com[0]], [-com[1], com[0], 0.0]])
    return np.block([[inertia + mass * cx @ cx.T, mass * cx], [mass * cx.T, mass * np.eye(3)]])


def axis_rotation(axis: FloatArray, angle: SX) -> SX:
    """Rotation (3, 3) by ``angle`` about the unit ``axis`` (Rodrigues' formula)."""
    k = SX(skew(axis))
    return SX.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def motion_subspace(tree: BodyTree, i: int) -> FloatArray:
    """``S_i`` (6,) of joint ``i``: ``[a; 0]`` (revolute) or ``[0; a]`` (prismatic)."""
    zero = np.zeros(3)
    if tree.joint_types[i] == "prismatic":
        return np.concatenate([zero, tree.axes[i]])
    return np.concatenate([tree.axes[i], zero])


def joint_pose(tree: BodyTree, i: int, qi: SX) -> Pose:
    """Pose ``(R, p)`` of body ``i`` in its parent body frame at joint position ``qi``."""
    t = tree.tree_poses[i]
    r_t, p_t = SX(t[:3, :3]), SX(t[:3, 3])
    if tree.joint_types[i] == "prismatic":
        return r_t, p_t + r_t @ SX(tree.axes[i]) * qi
    return r_t @ axis_rotation(tree.axes[i], qi), p_t


def _transforms(tree: BodyTree, q: SX) -> list[SX]:
    """``{}^i X_{lambda(i)}(q_i)`` for every body."""
    return [plucker(*joint_pose(tree, i, q[i])) for i in range(tree.n)]


def _base_acceleration(gravity: FloatArray) -> SX:
    return SX(np.concatenate([np.zeros(3), -np.asarray(gravity, dtype=float)]))


# -- kinematics ------------------------------------------------------------------------------
def body_poses(tree: BodyTree, q: SX) -> list[Pose]:
    """World poses ``(R_i, p_i)`` of all bodies: ``T_i = T_lambda(i) T_tree,i T_J(q_i)``."""
    out: list[Pose] = []
    for i in range(tree.n):
        r_j, p_j = joint_pose(tree, i, q[i])
        if tree.parents[i] < 0:
            out.append((r_j, p_j))
        else:
            r_p, p_p = out[tree.parents[i]]
            out.append((r_p @ r_j, p_p + r_p @ p_j))
    return out


def frame_pose(tree: BodyTree, name: str, q: SX) -> Pose:
    """World pose ``(R, p)`` of a link or joint frame (see :attr:`BodyTree.frames`)."""
    body, t = tree.frames[name]
    r_f, p_f = SX(t[:3, :3]), SX(t[:3, 3])
    if body < 0:
        return r_f, p_f
    r_b, p_b = body_poses(tree, q)[body]
    return r_b @ r_f, p_b + r_b @ p_f


def center_of_mass(tree: BodyTree, q: SX) -> SX:
    """Center of mass of the moving bodies ``c(q) = sum_i m_i (R_i c_i + p_i) / sum_i m_i``."""
    total = SX.zeros(3)
    for m, c, (r, p) in zip(tree.masses, tree.coms, body_poses(tree, q), strict=True):
        total += m * (r @ SX(c) + p)
    return total / tree.total_mass


def potential_energy(tree: BodyTree, q: SX, gravity: FloatArray) -> SX:
    """``V(q) = -sum_i m_i g_vec . (R_i c_i + p_i)`` [J] (zero at the world origin's height)."""
    g = SX(np.asarray(gravity, dtype=float))
    total = SX(0)
    for m, c, (r, p) in zip(tree.masses, tree.coms, body_poses(tree, q), strict=True):
        total -= m * ca.dot(g, r @ SX(c) + p)
    return total


def body_velocities(tree: BodyTree, q: SX, qd: SX) -> list[SX]:
    """Spatial velocities ``v_i = X_i v_lambda(i) + S_i qd_i`` (body coordinates)."""
    xs = _transforms(tree, q)
    vs: list[SX] = []
    for i in range(tree.n):
        s = SX(motion_subspace(tree, i))
        v_parent = vs[tree.parents[i]] if tree.parents[i] >= 0 else SX.zeros(6)
        vs.append(xs[i] @ v_parent + s * qd[i])
    return vs


def kinetic_energy(tree: BodyTree, q: SX, qd: SX) -> SX:
    """``T(q, qd) = 1/2 sum_i v_i^T I_i v_i`` [J], computed from body velocities (not ``M``)."""
    total = SX(0)
    for i, v in enumerate(body_velocities(tree, q, qd)):
        big_i = SX(spatial_inertia(tree.masses[i], tree.coms[i], tree.inertias[i]))
        total += 0.5 * ca.dot(v, big_i @ v)
    return total


# -- dynamics (Featherstone ch. 5-7) ---------------------------------------------------------
def rnea(tree: BodyTree, q: SX, qd: SX, qdd: SX, gravity: FloatArray) -> SX:
    """Inverse dynamics ``tau = M(q) qdd + n(q, qd)`` by the recursive Newton-Euler algorithm.

    Table 5.1: forward pass ``v_i = X_i v_lambda + S_i qd_i``,
    ``a_i = X_i a_lambda + S_i qdd_i + v_i x S_i qd_i`` with ``a_base = -[0; g_vec]``,
    ``f_i = I_i a_i + v_i x* I_i v_i``; backward pass ``tau_i = S_i^T f_i``,
    ``f_lambda += X_i^T f_i``.
    """
    xs = _transforms(tree, q)
    a_base = _base_acceleration(gravity)
    vs: list[SX] = []
    fs: list[SX] = []
    acc: list[SX] = []
    for i in range(tree.n):
        s = SX(motion_subspace(tree, i))
        p = tree.parents[i]
        v_p, a_p = (vs[p], acc[p]) if p >= 0 else (SX.zeros(6), a_base)
        v = xs[i] @ v_p + s * qd[i]
        a = xs[i] @ a_p + s * qdd[i] + crm(v) @ (s * qd[i])
        big_i = SX(spatial_inertia(tree.masses[i], tree.coms[i], tree.inertias[i]))
        vs.append(v)
        acc.append(a)
        fs.append(big_i @ a + crf(v) @ (big_i @ v))
    tau = [SX(0)] * tree.n
    for i in reversed(range(tree.n)):
        tau[i] = ca.dot(SX(motion_subspace(tree, i)), fs[i])
        if tree.parents[i] >= 0:
            fs[tree.parents[i]] = fs[tree.parents[i]] + xs[i].T @ fs[i]
    return ca.vertcat(*tau)


def bias_forces(tree: BodyTree, q: SX, qd: SX, gravity: FloatArray) -> SX:
    """``n(q, qd) = C(q, qd) qd + g(q) = RNEA(q, qd, 0)``."""
    return rnea(tree, q, qd, SX.zeros(tree.n), gravity)


def mass_matrix(tree: BodyTree, q: SX) -> SX:
    """Joint-space inertia matrix ``M(q)`` (n, n) by the composite-rigid-body algorithm.

    Table 6.2: ``I^c_lambda += X_i^T I^c_i X_i`` from the leaves inwards;
    ``M_ii = S_i^T I^c_i S_i`` and ``M_ij = M_ji = F^T S_j`` for every ancestor ``j`` of ``i``,
    with ``F = I^c_i S_i`` carried down the branch by ``F <- X^T F``.
    """
    xs = _transforms(tree, q)
    comp = [SX(spatial_inertia(m, c, i)) for m, c, i in
            zip(tree.masses, tree.coms, tree.inertias, strict=True)]
    mm = SX.zeros(tree.n, tree.n)
    for i in reversed(range(tree.n)):
        if tree.parents[i] >= 0:
            comp[tree.parents[i]] = comp[tree.parents[i]] + xs[i].T @ comp[i] @ xs[i]
    for i in range(tree.n):
        f = comp[i] @ SX(motion_subspace(tree, i))
        mm[i, i] = ca.dot(SX(motion_subspace(tree, i)), f)
        j = i
        while tree.parents[j] >= 0:
            f = xs[j].T @ f
            j = tree.parents[j]
            mm[i, j] = mm[j, i] = ca.dot(f, SX(motion_subspace(tree, j)))
    return mm


def aba(tree: BodyTree, q: SX, qd: SX, tau: SX, gravity: FloatArray) -> SX:
    """Forward dynamics ``qdd = M(q)^-1 (tau - n(q, qd))`` by the articulated-body algorithm.

    Table 7.1: pass 1 ``v_i``, ``c_i = v_i x S_i qd_i``, ``I^A_i = I_i``,
    ``p^A_i = v_i x* I_i v_i``; pass 2 (leaves inwards) ``U_i = I^A_i S_i``,
    ``d_i = S_i^T U_i``, ``u_i = tau_i - S_i^T p^A_i``,
    ``I^A_lambda += X_i^T (I^A_i - U_i U_i^T / d_i) X_i``,
    ``p^A_lambda += X_i^T (p^A_i + I^a_i c_i + U_i u_i / d_i)``; pass 3
    ``a'_i = X_i a_lambda + c_i``, ``qdd_i = (u_i - U_i^T a'_i) / d_i``,
    ``a_i = a'_i + S_i qdd_i``. Exact (no linear solve) and O(n).
    """
    xs = _transforms(tree, q)
    ss = [SX(motion_subspace(tree, i)) for i in range(tree.n)]
    vs: list[SX] = []
    cs: list[SX] = []
    ia: list[SX] = []
    pa: list[SX] = []
    for i in range(tree.n):
        p = tree.parents[i]
        v = xs[i] @ (vs[p] if p >= 0 else SX.zeros(6)) + ss[i] * qd[i]
        big_i = SX(spatial_inertia(tree.masses[i], tree.coms[i], tree.inertias[i]))
        vs.append(v)
        cs.append(crm(v) @ (ss[i] * qd[i]))
        ia.append(big_i)
        pa.append(crf(v) @ (big_i @ v))
    us: list[SX] = [SX.zeros(6)] * tree.n
    ds: list[SX] = [SX(0)] * tree.n
    uu: list[SX] = [SX(0)] * tree.n
    for i in reversed(range(tree.n)):
        us[i] = ia[i] @ ss[i]
        ds[i] = ca.dot(ss[i], us[i])
        uu[i] = tau[i] - ca.dot(ss[i], pa[i])
        p = tree.parents[i]
        if p >= 0:
            i_art = ia[i] - (us[i] @ us[i].T) / ds[i]
            p_art = pa[i] + i_art @ cs[i] + us[i] * (uu[i] / ds[i])
            ia[p] = ia[p] + xs[i].T @ i_art @ xs[i]
            pa[p] = pa[p] + xs[i].T @ p_art
    a_base = _base_acceleration(gravity)
    acc: list[SX] = []
    qdd: list[SX] = []
    for i in range(tree.n):
        p = tree.parents[i]
        a_prime = xs[i] @ (acc[p] if p >= 0 else a_base) + cs[i]
        qdd_i = (uu[i] - ca.dot(us[i], a_prime)) / ds[i]
        qdd.append(qdd_i)
        acc.append(a_prime + ss[i] * qdd_i)
    return ca.vertcat(*qdd)
