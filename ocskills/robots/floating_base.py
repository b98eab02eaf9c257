r"""Free-flyer coordinates of a floating base: MuJoCo's and Pinocchio's conventions, converted.

Both describe the root body's pose by its origin ``p`` in the world [m] and a unit quaternion of
its rotation ``R`` (body to world), followed by the joint angles:

- MuJoCo free joint: ``qpos = [p, w, x, y, z, q_j]`` (nq = 7 + n), ``qvel = [pdot, omega_b,
  qd_j]`` (nv = 6 + n): the linear velocity of the origin in **world** axes, the angular velocity
  in **body** axes.
- Pinocchio ``JointModelFreeFlyer``: ``q = [p, x, y, z, w, q_j]``, ``v = [R^T pdot, omega_b,
  qd_j]``: linear and angular velocity both in **body** axes.

So ``v = T(q) qvel`` with ``T = blockdiag(R^T, I_3, P)`` (``P`` permutes the joints when the two
models order them differently), and for every quantity linear in the velocity

.. math:: M_{mj} = T^T M_{pin} T, \qquad J_{mj} = J_{pin} T,

since the kinetic energy ``v^T M v / 2`` and the velocities ``J v`` do not depend on coordinates.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array

#: Sizes of the free-flyer part of the configuration and of the velocity.
FREE_NQ, FREE_NV = 7, 6


def quat_matrix(quat_wxyz: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion ``(w, x, y, z)`` (normalized first)."""
    quat = check_array("quaternion", quat_wxyz, (4,))
    w, x, y, z = quat / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def joint_permutation(source: Sequence[str], target: Sequence[str]) -> np.ndarray:
    """Indices ``perm`` (n,) with ``target[k] == source[perm[k]]``.

    Raises
    ------
    UnknownNameError
        For a target name that is not in ``source``.
    ConfigError
        If the two lists are not permutations of each other (duplicates, extra names).
    """
    for name in target:
        if name not in source:
            raise UnknownNameError("joint", name, source)
    if sorted(source) != sorted(target):
        raise ConfigError(f"joint lists {list(source)} and {list(target)} are not permutations")
    index = {name: i for i, name in enumerate(source)}
    return np.array([index[name] for name in target], dtype=int)


def _perm(perm: np.ndarray | None, n: int) -> np.ndarray:
    if perm is None:
        return np.arange(n)
    p = np.asarray(perm, dtype=int)
    if p.shape != (n,) or sorted(p.tolist()) != list(range(n)):
        raise ConfigError(f"perm must be a permutation of range({n}), got {p.tolist()}")
    return p


def _qpos(qpos: FloatArray) -> FloatArray:
    q = check_array("qpos", qpos, (None,))
    if q.size < FREE_NQ:
        raise ShapeError("qpos (7 free-flyer + n joint coordinates)", (FREE_NQ,), q.shape)
    return q


def pinocchio_from_mujoco_q(qpos: FloatArray, perm: np.ndarray | None = None) -> FloatArray:
    """Pinocchio ``q`` (7 + n,) of a MuJoCo ``qpos``: quaternion ``wxyz -> xyzw``.

    ``perm`` (n,) orders the joints: Pinocchio joint ``k`` is MuJoCo joint ``perm[k]``.
    """
    q = _qpos(qpos)
    joints = q[FREE_NQ:][_perm(perm, q.size - FREE_NQ)]
    return np.concatenate([q[:3], q[4:7], q[3:4], joints])


def mujoco_from_pinocchio_q(q: FloatArray, perm: np.ndarray | None = None) -> FloatArray:
    """MuJoCo ``qpos`` (7 + n,) of a Pinocchio ``q``; inverse of :func:`pinocchio_from_mujoco_q`."""
    qv = _qpos(q)
    n = qv.size - FREE_NQ
    joints = np.empty(n)
    joints[_perm(perm, n)] = qv[FREE_NQ:]
    return np.concatenate([qv[:3], qv[6:7], qv[3:6], joints])


def velocity_map(qpos: FloatArray, perm: np.ndarray | None = None) -> FloatArray:
    """``T`` (6 + n, 6 + n) with Pinocchio ``v = T qvel`` at the MuJoCo configuration ``qpos``.

    ``T = blockdiag(R^T, I_3, P)``: the linear velocity rotated from world into body axes, the
    angular velocity unchanged, the joint velocities permuted (``P[k, perm[k]] = 1``).
    """
    q = _qpos(qpos)
    n = q.size - FREE_NQ
    t = np.zeros((FREE_NV + n, FREE_NV + n))
    t[:3, :3] = quat_matrix(q[3:7]).T
    t[3:6, 3:6] = np.eye(3)
    t[FREE_NV + np.arange(n), FREE_NV + _perm(perm, n)] = 1.0
    return t


def pinocchio_from_mujoco_v(
    qpos: FloatArray, qvel: FloatArray, perm: np.ndarray | None = None
) -> FloatArray:
    """Pinocchio ``v`` (6 + n,) of a MuJoCo ``qvel`` at ``qpos``: ``v = T qvel``."""
    t = velocity_map(qpos, perm)
    return t @ check_array("qvel", qvel, (t.shape[0],))


def mujoco_from_pinocchio_v(
    qpos: FloatArray, v: FloatArray, perm: np.ndarray | None = None
) -> FloatArray:
    """MuJoCo ``qvel`` (6 + n,) of a Pinocchio ``v`` at ``qpos``: ``qvel = T^T v``."""
    t = velocity_map(qpos, perm)
    return t.T @ check_array("v", v, (t.shape[0],))
