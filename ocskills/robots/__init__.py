"""Robot descriptions: planar chains, the catalogue of the thesis' robots, URDF writing and parsing.

The one source of every robot: :mod:`ocskills.symbolic`, :mod:`ocskills.numeric` and
:mod:`ocskills.sim` all build their models from the URDF generated here.
"""

from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.robots.chain_spec import POINT_INERTIA, LinkSpec, PlanarChainSpec, chain_to_urdf
from ocskills.robots.model_files import load_urdf_text, validate_urdf_text, write_models
from ocskills.robots.urdf import UrdfJoint, UrdfLink, UrdfTree, parse_urdf

__all__ = [
    "POINT_INERTIA",
    "LinkSpec",
    "PlanarChainSpec",
    "UrdfJoint",
    "UrdfLink",
    "UrdfTree",
    "chain_to_urdf",
    "load_urdf_text",
    "parse_urdf",
    "robot_names",
    "robot_spec",
    "validate_urdf_text",
    "write_models",
]
