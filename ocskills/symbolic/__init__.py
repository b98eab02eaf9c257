"""Symbolic robot models: CasADi rigid-body dynamics, integrators, exact Jacobians.

Re-exports only; see the modules for the notation. The Pinocchio model
(:mod:`ocskills.numeric.pinocchio_model`) is not imported here, so that ``import
ocskills.symbolic`` does not load Pinocchio.
"""

from ocskills.symbolic.integrators import INTEGRATORS, integrator
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics
from ocskills.symbolic.rigid_body import BodyTree, body_tree

__all__ = [
    "INTEGRATORS",
    "BodyTree",
    "OdeDynamics",
    "SymbolicModel",
    "body_tree",
    "integrator",
]
