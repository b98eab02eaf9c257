"""The ``Plan.info`` record of the AICO planner (:mod:`ocskills.control.aico.driver`)."""

from __future__ import annotations

from dataclasses import dataclass

from ocskills.control.aico.sweep import Sweep
from ocskills.control.info import SolveInfo
from ocskills.core.types import FloatArray


@dataclass(frozen=True)
class GuardInfo:
    """What the divergence guard (:mod:`ocskills.control.aico.guard`) did.

    Attributes
    ----------
    mode : {"off", "on_failure", "always"}
        The ``guard`` option.
    restarted : bool
        Whether the plain iteration failed and was restarted with the guard.
    proximal_weight : float
        The final proximal weight ``lambda`` (0 without a guarded run).
    reason : str or None
        The failure of the plain run that caused the restart.
    unguarded_history : tuple of float
        ``L`` of the plain run before the restart (empty without one).
    unguarded_iterations : int
        Sweeps of the plain run before the restart (0 without one).
    accepted, rejected : int
        Accepted and rejected sweeps of the guarded run (0 without one).
    """

    mode: str
    restarted: bool = False
    proximal_weight: float = 0.0
    reason: str | None = None
    unguarded_history: tuple[float, ...] = ()
    unguarded_iterations: int = 0
    accepted: int = 0
    rejected: int = 0


@dataclass(frozen=True, kw_only=True, eq=False)
class AicoInfo(SolveInfo):
    """What AICO reports besides its plan.

    Attributes
    ----------
    stop_reason : str
        ``"relative_change"`` (converged), ``"max_iterations"``, ``"proximal_weight_overflow"``
        (the guard's ``lambda`` exceeded ``max_proximal_weight``) or ``"callback"``.
    task_cost : float
        Cost of the plan's trajectory without the limit penalties.
    penalty : float
        The active limit penalties (``plan.cost = task_cost + penalty``).
    dynamics_defect : float
        ``max_t |x_{t+1} - f(x_t, u_t)|`` of the plan's trajectory.
    sweep : Sweep or None
        The last message sweep (messages, beliefs, controller).
    u_limit_active : int
        Number of steps with an active torque limit.
    process_noise : ndarray, shape (T, n_x, n_x)
        ``Q_t`` of the last sweep.
    simulate : str
        The ``simulate`` option.
    eta : float
        The learning rate.
    guard : GuardInfo
        What the divergence guard did.
    """

    task_cost: float
    penalty: float
    dynamics_defect: float
    sweep: Sweep | None
    u_limit_active: int
    process_noise: FloatArray
    simulate: str
    eta: float
    guard: GuardInfo
