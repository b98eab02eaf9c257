"""Core: exceptions, protocols, records, the one roll-out loop, shape checks, seeding, files."""

from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    DivergenceError,
    MissingDependencyError,
    ModelError,
    NonFiniteError,
    OcskillsError,
    OutputError,
    ShapeError,
    SolverError,
    UnknownNameError,
)
from ocskills.core.io import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_npz,
    ensure_dir,
    read_json,
)
from ocskills.core.protocols import AffinePolicy, Cost, Dynamics, Policy, Simulator, Task
from ocskills.core.records import Rollout, Trajectory
from ocskills.core.rollout import Simulation, simulate, simulator_step
from ocskills.core.seeding import make_rng, spawn_seeds
from ocskills.core.shapes import check_array, check_bounds, check_in_bounds

__all__ = [
    "AffinePolicy",
    "BoundsError",
    "ConfigError",
    "Cost",
    "DivergenceError",
    "Dynamics",
    "MissingDependencyError",
    "ModelError",
    "NonFiniteError",
    "OcskillsError",
    "OutputError",
    "Policy",
    "Rollout",
    "ShapeError",
    "Simulation",
    "Simulator",
    "SolverError",
    "Task",
    "Trajectory",
    "UnknownNameError",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_npz",
    "check_array",
    "check_bounds",
    "check_in_bounds",
    "ensure_dir",
    "make_rng",
    "read_json",
    "simulate",
    "simulator_step",
    "spawn_seeds",
]
