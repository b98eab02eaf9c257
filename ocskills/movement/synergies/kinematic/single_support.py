r"""Single support on the left sole (thesis Sec. 6.4.2): the weight shift and the SS-KS setup.

The robot stands on its left sole with the right leg lifted. Two ways to balance it:

- DS-KS: the double-support synergies, their outputs used for the left-leg joints only, the CoP
  reference at the centre of the left sole. :func:`weight_shift` finds the synergy parameters
  ``s0`` at which the posture ``q(s0)`` with the right leg lifted has its pCoM there (the
  thesis' ``s_x = 0, s_z = 0.195``), by the fixed-point iteration
  ``s <- s + (y* - f(q(s))) / h`` on the nearly linear map of Fig. 6.6;
- SS-KS: new synergies built by the construction of Fig. 6.4 from that posture with the left-leg
  joints only (step 1 alone: no second foot to bring back), the polygon being the left sole
  (:func:`single_support_setup`), ``s = 0`` at the posture.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, SolverError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.synergies.kinematic.analysis import pcom_of_postures
from ocskills.movement.synergies.kinematic.jpi_ik import JpiTwoStep
from ocskills.movement.synergies.kinematic.polygon import support_polygon
from ocskills.movement.synergies.kinematic.setup import SynergySetup, chain_joints
from ocskills.movement.synergies.kinematic.synergies import KinematicSynergies


def lifted_posture(setup: SynergySetup, q: ArrayLike, lifted: Mapping[str, float]) -> FloatArray:
    """Joint angles (n,) [rad]: ``q`` (n,) with the joints named in ``lifted`` set to its values.

    Raises
    ------
    UnknownNameError
        For a joint the robot does not have.
    ConfigError
        If a named joint is one of the support (left) leg's.
    """
    names = setup.spec.joint_names
    support = chain_joints(setup.spec, setup.left_foot)
    out = check_array("q", q, (len(names),)).copy()
    for name, value in lifted.items():
        if name not in names:
            raise UnknownNameError("joint", name, names)
        if name in support:
            raise ConfigError(f"joint {name!r} belongs to the support leg {list(support)}; the "
                              "lifted posture may set only the other joints")
        out[names.index(name)] = float(value)
    return out


def weight_shift(setup: SynergySetup, synergies: KinematicSynergies,
                 lifted: Mapping[str, float], *, tol: float = 1e-7,
                 max_iter: int = 50) -> tuple[FloatArray, FloatArray]:
    """DS-KS parameters ``s0`` (2,) and posture (n,) [rad] with the pCoM over the left sole.

    The posture is ``q(s0)`` of the double-support ``synergies`` with the joints of ``lifted``
    overridden (:func:`lifted_posture`); its pCoM is within ``tol`` [m] of the left sole's
    centre.

    Raises
    ------
    ConfigError
        Not the double-support setup, ``tol`` not a positive finite number [m] or ``max_iter``
        not a positive integer.
    SolverError
        If the iteration leaves [-1, 1] or does not converge in ``max_iter`` steps.
    """
    if not setup.double_support:
        raise ConfigError("weight_shift needs the double-support setup")
    if not (isinstance(tol, int | float) and np.isfinite(tol) and tol > 0):
        raise ConfigError(f"weight_shift's tol must be a positive finite distance [m], got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise ConfigError(f"weight_shift's max_iter must be a positive integer, got {max_iter!r}")
    target = setup.left_pose[:2, 3] - setup.polygon.center
    s = np.zeros(2)
    for _ in range(max_iter):
        q = lifted_posture(setup, synergies.joint_targets(s), lifted)
        error = target - pcom_of_postures(setup, q[None])[0]
        if np.linalg.norm(error) < tol:
            return s, q
        s = s + error / setup.polygon.half
        if np.any(np.abs(s) > 1.0):
            raise SolverError(f"weight shift: the pCoM cannot reach the left sole's centre within "
                              f"the synergies' range (s = {s.tolist()})")
    raise SolverError(f"weight shift did not converge in {max_iter} steps "
                      f"(pCoM error {float(np.linalg.norm(error)):.3g} m)")


def single_support_setup(setup: SynergySetup, q: ArrayLike, *, tol: float = 1e-6) -> SynergySetup:
    """The SS-KS setup: ``q_init = q`` (n,) [rad] standing on the left sole of ``setup``.

    The left sole keeps its rest pose, the polygon is that sole's rectangle (from its corner
    frames), the synergy joints are the left leg's, and there is no step 2
    (``double_support=False``).

    Raises
    ------
    ConfigError
        If the pCoM of ``q`` is farther than ``tol`` [m] from the left sole's centre (an
        infeasible initial posture for single support).
    """
    kin = JpiTwoStep(setup)
    kin.reset(check_array("q", q, (setup.spec.n_joints,)))
    poses = kin.poses()
    model, data = kin.pin.model, kin.pin.data
    pin.framesForwardKinematics(model, data, kin.q)
    corners = [f for f in setup.spec.frame_names if f.startswith(f"{setup.left_foot}_")]
    polygon = support_polygon(np.array([data.oMf[model.getFrameId(c)].translation
                                        for c in corners]))
    offset = float(np.linalg.norm(poses.pcom - polygon.center))
    if offset > tol:
        raise ConfigError(f"infeasible single-support posture: its pCoM is {offset:.3g} m from "
                          f"the centre of the support sole (tolerance {tol:g} m)")
    return SynergySetup(
        spec=setup.spec, q_init=np.array(poses.q), base_pose=poses.base, polygon=polygon,
        left_foot=setup.left_foot, right_foot=setup.right_foot, upright=setup.upright,
        synergy_joints=chain_joints(setup.spec, setup.left_foot), right_joints=(),
        left_pose=poses.left, right_in_left=np.linalg.inv(poses.left) @ poses.right,
        upright_rotation=poses.upright, double_support=False,
    )
