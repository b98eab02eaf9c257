"""MuJoCo twins of the robot models (chains and trees): build from the URDF, step, roll out."""

from ocskills.sim.build import build_mjspec, compile_mjspec
from ocskills.sim.foot_pressure import FootPressure, center_of_pressure, foot_pressure, measured_cop
from ocskills.sim.rollout import batch_rollout, rollout_loop
from ocskills.sim.tree_build import build_tree_mjspec
from ocskills.sim.tree_twin import TreeTwin
from ocskills.sim.twin import MujocoTwin

__all__ = [
    "FootPressure",
    "MujocoTwin",
    "TreeTwin",
    "batch_rollout",
    "build_mjspec",
    "build_tree_mjspec",
    "center_of_pressure",
    "compile_mjspec",
    "foot_pressure",
    "measured_cop",
    "rollout_loop",
]
