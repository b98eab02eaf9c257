"""MuJoCo twins of the robot models: build from the URDF, step, batch rollouts."""

from ocskills.sim.build import build_mjspec, compile_mjspec
from ocskills.sim.rollout import batch_rollout, rollout_loop
from ocskills.sim.twin import MujocoTwin

__all__ = [
    "MujocoTwin",
    "batch_rollout",
    "build_mjspec",
    "compile_mjspec",
    "rollout_loop",
]
