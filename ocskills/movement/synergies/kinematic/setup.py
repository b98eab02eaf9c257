r"""The synergy setup: the robot, its initial posture ``q_init`` and what the synergies control.

Thesis Sec. 6.3 (a)-(c): the output is the projected CoM (pCoM), the joints under the synergies
are those of both legs (the chains from the root to the two sole frames; 12 on the HOAP-2), the
others stay at ``q_init``; the extra constraints are double support (the right sole keeps its
pose relative to the left) and an upright torso. :func:`initial_posture` stands the robot with
flat soles on the floor (z = 0) and moves the pCoM to the centre of the support polygon with the
legs (placo, :func:`~ocskills.numeric.com_ik.shift_com`), so that ``f_x(q_init) = f_y(q_init)
= 0`` in the polygon's coordinates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import BoundsError, ConfigError, SolverError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.synergies.kinematic.polygon import SupportPolygon, support_polygon
from ocskills.numeric.com_ik import shift_com
from ocskills.numeric.placo_model import load_placo, set_placo_configuration
from ocskills.robots.tree_spec import TreeSpec

#: Tolerance [m] / [rad] of "flat on the floor": sole heights and tilts at q_init.
FLAT_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class SynergySetup:
    """A robot in its initial posture, ready for the synergy construction.

    Attributes
    ----------
    spec : TreeSpec
        The robot (floating base).
    q_init : ndarray, shape (n,)
        Initial joint angles [rad] in ``spec.joint_names`` order.
    base_pose : ndarray, shape (4, 4)
        World pose of the floating base at ``q_init`` (soles on the floor, z = 0).
    polygon : SupportPolygon
        The double-support rectangle in the world [m].
    left_foot, right_foot : str
        Sole frames; the left sole is the fixed reference, the right one keeps ``right_in_left``.
    upright : str
        Frame whose world orientation is kept (the torso).
    synergy_joints : tuple of str
        The joints under the synergies (both legs).
    right_joints : tuple of str
        The joints that move the right foot back (step 2 of Fig. 6.4).
    left_pose : ndarray, shape (4, 4)
        World pose of the left sole at ``q_init``.
    right_in_left : ndarray, shape (4, 4)
        Pose of the right sole in the left sole's frame at ``q_init``.
    upright_rotation : ndarray, shape (3, 3)
        World orientation of ``upright`` at ``q_init``.
    double_support : bool
        Whether the right sole must keep ``right_in_left`` (step 2 of Fig. 6.4); ``False`` for
        single-support synergies on the left sole (:mod:`~ocskills.movement.synergies.
        kinematic.single_support`), whose polygon is that sole's.
    """

    spec: TreeSpec
    q_init: FloatArray
    base_pose: FloatArray
    polygon: SupportPolygon
    left_foot: str
    right_foot: str
    upright: str
    synergy_joints: tuple[str, ...]
    right_joints: tuple[str, ...]
    left_pose: FloatArray
    right_in_left: FloatArray
    upright_rotation: FloatArray
    double_support: bool = True

    def joints(self, q: FloatArray) -> dict[str, float]:
        """Joint angles (n,) [rad] as a dict by name.

        Raises
        ------
        ShapeError
            ``q`` is not one angle per joint of ``spec``.
        """
        angles = check_array("q", q, (len(self.spec.joint_names),))
        return dict(zip(self.spec.joint_names, (float(v) for v in angles), strict=True))

    @property
    def synergy_index(self) -> FloatArray:
        """Indices (m,) of :attr:`synergy_joints` in ``spec.joint_names``."""
        names = self.spec.joint_names
        return np.array([names.index(j) for j in self.synergy_joints], dtype=int)


def chain_joints(spec: TreeSpec, frame: str) -> tuple[str, ...]:
    """Names of the joints from the root to the body carrying ``frame``, root first.

    Raises
    ------
    UnknownNameError
        If ``frame`` is not a frame of ``spec``.
    """
    bodies = {b.name: b for b in spec.bodies}
    name: str | None = spec.frame(frame).parent
    out: list[str] = []
    while name is not None:
        body = bodies[name]
        if body.joint is not None:
            out.append(body.joint.name)
        name = body.parent
    return tuple(reversed(out))


def _check_frames(spec: TreeSpec, names: Sequence[str]) -> None:
    for name in names:
        if name not in spec.frame_names:
            raise UnknownNameError("frame", name, spec.frame_names)


def _corners(spec: TreeSpec, feet: Sequence[str]) -> list[str]:
    corners = [f for f in spec.frame_names if any(f.startswith(f"{foot}_") for foot in feet)]
    if len(corners) < 4:
        raise ConfigError(
            f"the support polygon needs the sole corner frames '{{foot}}_*' of {list(feet)}; "
            f"found {corners}"
        )
    return corners


def initial_posture(
    spec: TreeSpec,
    posture: Mapping[str, float],
    *,
    left_foot: str = "left_sole",
    right_foot: str = "right_sole",
    upright: str = "torso",
) -> SynergySetup:
    """Stand ``spec`` in ``posture`` with flat soles and the pCoM at the polygon's centre.

    Parameters
    ----------
    spec : TreeSpec
        The robot, with a floating base, the two sole frames and their corner frames
        (``{foot}_*``, e.g. :func:`~ocskills.robots.biped.sole_parts`).
    posture : mapping of str to float
        Joint angles [rad] by name (joints not named are 0); the legs are then adjusted (placo)
        to centre the pCoM, the other joints are kept.
    left_foot, right_foot : str
        Sole frames.
    upright : str
        Frame (or body) kept upright.

    Raises
    ------
    UnknownNameError
        For a frame or joint the robot does not have.
    BoundsError
        If a joint of ``posture`` is outside its range.
    ConfigError
        If the robot has no floating base or sole corners, or the soles are not flat on a common
        floor in ``posture`` (an infeasible initial posture).
    SolverError
        If the legs cannot bring the pCoM to the polygon's centre (infeasible initial posture).
    """
    if not spec.floating_base:
        raise ConfigError(f"robot {spec.name!r} has no floating base: it cannot stand on its feet")
    _check_frames(spec, (left_foot, right_foot))
    if upright not in spec.frame_names and upright not in {b.name for b in spec.bodies}:
        raise UnknownNameError("frame", upright, spec.frame_names)
    corners = _corners(spec, (left_foot, right_foot))
    names = spec.joint_names
    lo, hi = spec.joint_limits
    for name, value in posture.items():
        if name not in names:
            raise UnknownNameError("joint", name, names)
        i = names.index(name)
        if not lo[i] <= value <= hi[i]:
            raise BoundsError(
                f"initial posture: joint {name!r} = {value} rad is outside its range "
                f"[{lo[i]:.4g}, {hi[i]:.4g}]"
            )
    robot = load_placo(spec)
    set_placo_configuration(robot, np.eye(4), posture)
    feet = [np.array(robot.get_T_world_frame(f)) for f in (left_foot, right_foot)]
    tilt = max(float(np.max(np.abs(p[:3, :3] - np.eye(3)))) for p in feet)
    if tilt > FLAT_TOL or abs(feet[0][2, 3] - feet[1][2, 3]) > FLAT_TOL:
        raise ConfigError(
            f"infeasible initial posture: the soles are not flat on a common floor (tilt "
            f"{tilt:.3g}, height difference {abs(feet[0][2, 3] - feet[1][2, 3]):.3g} m); "
            "the synergies need both feet flat and level"
        )
    base = np.eye(4)
    base[2, 3] = -feet[0][2, 3]
    set_placo_configuration(robot, base, posture)
    points = np.array([robot.get_T_world_frame(c)[:3, 3] for c in corners])
    polygon = support_polygon(points)
    legs = chain_joints(spec, left_foot) + chain_joints(spec, right_foot)
    try:
        shift_com(robot, polygon.center, feet=(left_foot, right_foot), upright=upright,
                  active=legs)
    except SolverError as exc:
        raise SolverError(
            f"infeasible initial posture: the legs cannot bring the pCoM to the centre "
            f"{polygon.center.tolist()} of the support polygon ({exc})"
        ) from exc
    q = np.array([robot.get_joint(n) for n in names], dtype=float)
    left = np.array(robot.get_T_world_frame(left_foot))
    right = np.array(robot.get_T_world_frame(right_foot))
    return SynergySetup(
        spec=spec, q_init=q, base_pose=np.array(robot.get_T_world_fbase()), polygon=polygon,
        left_foot=left_foot, right_foot=right_foot, upright=upright, synergy_joints=legs,
        right_joints=chain_joints(spec, right_foot), left_pose=left,
        right_in_left=np.linalg.inv(left) @ right,
        upright_rotation=np.array(robot.get_T_world_frame(upright))[:3, :3],
    )
