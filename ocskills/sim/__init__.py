"""MuJoCo twins of the robot models (chains and trees): build from the URDF, step, roll out."""

from ocskills.sim.build import build_mjspec, compile_mjspec
from ocskills.sim.rollout import batch_rollout, rollout_loop
from ocskills.sim.tree_build import build_tree_mjspec
from ocskills.sim.tree_twin import TreeTwin
from ocskills.sim.twin import MujocoTwin

__all__ = [
    "MujocoTwin",
    "TreeTwin",
    "batch_rollout",
    "build_mjspec",
    "build_tree_mjspec",
    "compile_mjspec",
    "rollout_loop",
]
