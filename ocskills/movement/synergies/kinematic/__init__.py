"""Kinematic synergies for humanoid balance (thesis ch. 6): tables, superposition, closed loop."""

from ocskills.movement.synergies.kinematic.analysis import (
    SuperpositionMap,
    pcom_of_postures,
    r_squared,
    superposition_map,
)
from ocskills.movement.synergies.kinematic.balance import BalanceController, Gains, synergy_rate
from ocskills.movement.synergies.kinematic.cache import cache_dir, cached_synergies
from ocskills.movement.synergies.kinematic.closed_loop import (
    BalanceRun,
    CopController,
    feet_cop,
    run_balance,
    standing_qpos,
    synergy_twin,
)
from ocskills.movement.synergies.kinematic.joint_motion import JointMotion, keyframe_trajectory
from ocskills.movement.synergies.kinematic.jpi_ik import JpiTwoStep
from ocskills.movement.synergies.kinematic.placo_ik import PlacoTwoStep
from ocskills.movement.synergies.kinematic.polygon import (
    SupportPolygon,
    check_synergy_parameters,
    support_polygon,
)
from ocskills.movement.synergies.kinematic.setup import SynergySetup, chain_joints, initial_posture
from ocskills.movement.synergies.kinematic.single_support import (
    lifted_posture,
    single_support_setup,
    weight_shift,
)
from ocskills.movement.synergies.kinematic.synergies import (
    BACKENDS,
    KinematicSynergies,
    build_synergies,
    make_backend,
)
from ocskills.movement.synergies.kinematic.table import SynergyTable, build_table, parameter_grid
from ocskills.movement.synergies.kinematic.two_step import Poses, Residuals, TwoStepIK, residuals

__all__ = [
    "BACKENDS", "BalanceController", "BalanceRun", "CopController", "Gains", "JointMotion",
    "JpiTwoStep", "KinematicSynergies", "PlacoTwoStep", "Poses", "Residuals",
    "SuperpositionMap", "SupportPolygon", "SynergySetup", "SynergyTable", "TwoStepIK",
    "build_synergies", "build_table", "cache_dir", "cached_synergies", "chain_joints",
    "check_synergy_parameters", "feet_cop", "initial_posture", "keyframe_trajectory",
    "lifted_posture", "make_backend", "parameter_grid", "pcom_of_postures", "r_squared",
    "residuals", "run_balance", "single_support_setup", "standing_qpos", "superposition_map",
    "support_polygon", "synergy_rate", "synergy_twin", "weight_shift",
]
