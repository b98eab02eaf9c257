"""Optimal-control core: LQR, Riccati, iLQG, AICO, tracking and QP inverse dynamics.

Time-varying LQR (Riccati), iLQG and AICO handle torque and joint limits; tracking controllers
(PD, inverse dynamics) and torque-constrained inverse dynamics as a QP follow given trajectories.

Every planner depends only on the :class:`~ocskills.core.protocols.Dynamics` protocol and the
:class:`~ocskills.control.costs.trajectory_cost.TrajectoryCost` interface: it solves an
:class:`~ocskills.control.problem.OptimalControlProblem` through
:func:`~ocskills.control.solve.solve` (the options' type picks the planner) and returns a
:class:`~ocskills.control.plan.Plan` whose policy is ``u_t = k_t + K_t x_t``.
"""

from ocskills.control.aico.driver import aico
from ocskills.control.aico.info import AicoInfo, GuardInfo
from ocskills.control.aico.options import AicoOptions
from ocskills.control.costs.casadi_cost import CasadiCost
from ocskills.control.costs.limit_costs import JointLimitCost, TorqueLimitCost
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.sum_cost import SumCost
from ocskills.control.costs.trajectory_cost import QuadraticModel, TrajectoryCost
from ocskills.control.dynamics.linearize import Linearization, linearize_trajectory
from ocskills.control.ilqg.driver import NoiseModel, ilqg
from ocskills.control.ilqg.info import ILQGInfo
from ocskills.control.ilqg.options import ILQGOptions
from ocskills.control.info import IterationRecord, PhaseCalls, PhaseTimings, SolveInfo
from ocskills.control.lq.info import RiccatiInfo
from ocskills.control.lq.lqr import LqrResult, dlqr, linearize, lqr
from ocskills.control.lq.options import RiccatiOptions
from ocskills.control.lq.riccati import expected_cost, solve_lq, solve_tvlqr
from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.solve import solve
from ocskills.control.tracking.controllers import DesiredTrajectory, InverseDynamicsPolicy, PDPolicy
from ocskills.control.tracking.id_qp import (
    ConstrainedInverseDynamicsPolicy,
    IdQpError,
    build_id_qp,
    solve_id_qp,
)
from ocskills.control.validation.execute import ExecutionReport, execute
from ocskills.control.validation.execute_batch import BatchExecutionReport, execute_batch

__all__ = [
    "AicoInfo",
    "AicoOptions",
    "BatchExecutionReport",
    "CasadiCost",
    "ConstrainedInverseDynamicsPolicy",
    "DesiredTrajectory",
    "ExecutionReport",
    "GuardInfo",
    "ILQGInfo",
    "ILQGOptions",
    "IdQpError",
    "InverseDynamicsPolicy",
    "IterationRecord",
    "JointLimitCost",
    "Linearization",
    "LqrResult",
    "NoiseModel",
    "OptimalControlProblem",
    "PDPolicy",
    "PhaseCalls",
    "PhaseTimings",
    "Plan",
    "QuadraticCost",
    "QuadraticModel",
    "RiccatiInfo",
    "RiccatiOptions",
    "SolveInfo",
    "SumCost",
    "TimeVaryingLinearPolicy",
    "TorqueLimitCost",
    "TrajectoryCost",
    "aico",
    "build_id_qp",
    "dlqr",
    "execute",
    "execute_batch",
    "expected_cost",
    "ilqg",
    "linearize",
    "linearize_trajectory",
    "lqr",
    "solve",
    "solve_id_qp",
    "solve_lq",
    "solve_tvlqr",
]
