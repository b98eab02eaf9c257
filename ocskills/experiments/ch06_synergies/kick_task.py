"""The single-support kick task of ch. 6 (Sec. 6.4.2).

Shared by ch6-single-support and ch6-robustness (its K_P / K_D grid).
The robot stands on its left sole with the right leg lifted (``lift``, joint angles [rad]); the
waist and the right leg's hip pitch and knee follow the keyframes ``kick`` at ``kick_times``
(offsets [rad] added to the lifted angles for the lifted joints, absolute for the waist).
Three ways to run it: ``"ds"`` (the double-support synergies on the left leg, started at the
weight-shift parameters, reference the left sole's centre), ``"ss"`` (the single-support
synergies, reference their polygon's centre) and ``"none"`` (no control, the start posture
held). A fall is a pelvis tilt above 0.5 rad (the torso bends with the waist).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocskills.core.shapes import FloatArray
from ocskills.experiments.ch06_synergies.common import hoap2_synergies
from ocskills.experiments.framework.schema import ListOf, Number, Record, Schema
from ocskills.movement.synergies.kinematic import (
    BalanceRun,
    Gains,
    KinematicSynergies,
    SynergySetup,
    cached_synergies,
    run_balance,
    synergy_twin,
)
from ocskills.movement.synergies.kinematic.joint_motion import JointMotion
from ocskills.movement.synergies.kinematic.single_support import (
    single_support_setup,
    weight_shift,
)

#: The lifted joints and the joints of the kick (keys of the budget's ``lift`` and ``kick``).
LIFTED = ("right_hip_pitch", "right_knee", "right_ankle_pitch")
KICKED = ("waist", "right_hip_pitch", "right_knee")
#: The three runs of the task.
MODES = ("ds", "ss", "none")
_ANGLE = Number(-3.2, 3.2)
KICK_SCHEMA: Schema = {
    "lift": Record({name: _ANGLE for name in LIFTED}),
    "kick_times": ListOf(Number(0.0, 600.0), 1, 64),
    "kick": Record({name: ListOf(_ANGLE, 1, 64) for name in KICKED}),
    "duration": Number(positive=True, maximum=600.0),
    "cop_filter": Number(0.0, 10.0),
    "sim_dt": Number(positive=True, maximum=0.01),
    "control_dt": Number(positive=True, maximum=0.1),
}


#: The budgets' lifted leg and kick.
KICK: dict[str, Any] = {
    # the lifted right leg (foot 2.6 cm above the floor) and the kick (our choices, see README)
    "lift": {"right_hip_pitch": -0.6, "right_knee": 1.2, "right_ankle_pitch": -0.6},
    "kick_times": [0.0, 2.0, 5.0, 6.5, 6.65, 6.8, 8.5, 11.0],
    "kick": {"waist": [0.0, 0.0, 0.72, 1.2, 1.2, 1.2, 1.2, 0.0],
             "right_hip_pitch": [0.0, 0.0, 0.0, 0.5, -0.8, -0.8, -0.8, 0.0],
             "right_knee": [0.0, 0.0, 0.0, 0.0, 0.0, -1.1, -1.1, 0.0]},
}


@dataclass(frozen=True, eq=False)
class KickTask:
    """Everything the kick runs need.

    Attributes
    ----------
    ds_setup, ds : SynergySetup, KinematicSynergies
        Double support: the setup and the DS-KS.
    s0 : ndarray, shape (2,)
        DS-KS parameters of the single-support start posture (the thesis' ``(0, 0.195)``).
    ss_setup, ss : SynergySetup, KinematicSynergies
        Single support on the left sole: the setup (``q_init`` the start posture) and the SS-KS.
    motion : JointMotion
        The lifted leg and the kick.
    """

    ds_setup: SynergySetup
    ds: KinematicSynergies
    s0: FloatArray
    ss_setup: SynergySetup
    ss: KinematicSynergies
    motion: JointMotion


def kick_task(config: Mapping[str, Any]) -> KickTask:
    """The task of ``config`` (keys of :data:`KICK_SCHEMA` and the synergy keys)."""
    ds_setup, ds = hoap2_synergies(config)
    lift = {name: float(config["lift"][name]) for name in LIFTED}
    s0, q = weight_shift(ds_setup, ds, lift)
    ss_setup = single_support_setup(ds_setup, q)
    ss = cached_synergies(ss_setup, str(config["backend"]), int(config["intervals"]))
    motion = JointMotion(ds_setup.spec.joint_names, lift,
                         [float(t) for t in config["kick_times"]],
                         {name: [float(v) for v in config["kick"][name]] for name in KICKED})
    return KickTask(ds_setup, ds, s0, ss_setup, ss, motion)


def run_kick(task: KickTask, mode: str, gains: Gains, config: Mapping[str, Any]) -> BalanceRun:
    """One run of the kick with ``mode`` in :data:`MODES` (``gains`` unused for ``"none"``)."""
    dt, control_dt = float(config["sim_dt"]), float(config["control_dt"])
    twin = synergy_twin(task.ds_setup, dt)
    if mode == "ds":
        setup, synergies, s0 = task.ds_setup, task.ds, task.s0
        target = task.ss_setup.polygon.center - task.ds_setup.polygon.center
    else:
        setup, synergies, s0, target = task.ss_setup, task.ss, np.zeros(2), np.zeros(2)
    return run_balance(twin, setup, synergies, float(config["duration"]),
                       gains=None if mode == "none" else gains,
                       reference=lambda t: target, control_dt=control_dt, s0=s0,
                       motion=task.motion, fall_body="pelvis",
                       cop_filter=float(config["cop_filter"]))
