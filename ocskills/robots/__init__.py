"""Robot descriptions: planar chains, kinematic trees with a floating base, the catalogue, URDF.

The one source of every robot: :mod:`ocskills.symbolic`, :mod:`ocskills.numeric` and
:mod:`ocskills.sim` all build their models from the URDF generated here.
"""

from ocskills.robots.biped import small_biped
from ocskills.robots.catalog import robot_names, robot_spec, tree_robot_names, tree_robot_spec
from ocskills.robots.chain_spec import POINT_INERTIA, LinkSpec, PlanarChainSpec, chain_to_urdf
from ocskills.robots.floating_base import (
    joint_permutation,
    mujoco_from_pinocchio_q,
    mujoco_from_pinocchio_v,
    pinocchio_from_mujoco_q,
    pinocchio_from_mujoco_v,
    velocity_map,
)
from ocskills.robots.model_files import load_urdf_text, validate_urdf_text, write_models
from ocskills.robots.tree_elements import (
    BodySpec,
    ContactBoxSpec,
    FrameSpec,
    InertialSpec,
    JointSpec,
    SensorSpec,
    box_inertial,
)
from ocskills.robots.tree_spec import TreeSpec
from ocskills.robots.urdf import UrdfJoint, UrdfLink, UrdfTree, parse_urdf
from ocskills.robots.urdf_writer import tree_to_urdf

__all__ = [
    "POINT_INERTIA",
    "BodySpec",
    "ContactBoxSpec",
    "FrameSpec",
    "InertialSpec",
    "JointSpec",
    "LinkSpec",
    "PlanarChainSpec",
    "SensorSpec",
    "TreeSpec",
    "UrdfJoint",
    "UrdfLink",
    "UrdfTree",
    "box_inertial",
    "chain_to_urdf",
    "joint_permutation",
    "load_urdf_text",
    "mujoco_from_pinocchio_q",
    "mujoco_from_pinocchio_v",
    "parse_urdf",
    "pinocchio_from_mujoco_q",
    "pinocchio_from_mujoco_v",
    "robot_names",
    "robot_spec",
    "small_biped",
    "tree_robot_names",
    "tree_robot_spec",
    "tree_to_urdf",
    "validate_urdf_text",
    "velocity_map",
    "write_models",
]
