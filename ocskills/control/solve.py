"""``solve(problem, options)``: one entry point for every planner, chosen by the options' type.

=============================  ==================================================  ===========
options                        planner                                             ``info``
=============================  ==================================================  ===========
:class:`RiccatiOptions`        time-varying LQR around the initial trajectory      RiccatiInfo
:class:`ILQGOptions`           iLQG with box control limits                        ILQGInfo
:class:`AicoOptions`           AICO with torque and joint limits (Algorithm 2)     AicoInfo
=============================  ==================================================  ===========

A new planner registers its options type and solver function in :data:`SOLVERS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, overload

from ocskills.control.aico.driver import solve_aico
from ocskills.control.aico.info import AicoInfo
from ocskills.control.aico.options import AicoOptions
from ocskills.control.ilqg.driver import solve_ilqg
from ocskills.control.ilqg.info import ILQGInfo
from ocskills.control.ilqg.options import ILQGOptions
from ocskills.control.info import IterationCallback
from ocskills.control.lq.info import RiccatiInfo
from ocskills.control.lq.options import RiccatiOptions
from ocskills.control.lq.planner import solve_riccati
from ocskills.control.plan import Plan
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.warm_start import Init
from ocskills.core.exceptions import ConfigError

#: ``solver(problem, options, init, callback) -> Plan`` per options type.
SOLVERS: dict[type, Callable[..., Plan[Any]]] = {
    RiccatiOptions: solve_riccati,
    ILQGOptions: solve_ilqg,
    AicoOptions: solve_aico,
}


@overload
def solve(problem: OptimalControlProblem, options: RiccatiOptions, init: Init = None,
          callback: IterationCallback | None = None) -> Plan[RiccatiInfo]: ...


@overload
def solve(problem: OptimalControlProblem, options: ILQGOptions, init: Init = None,
          callback: IterationCallback | None = None) -> Plan[ILQGInfo]: ...


@overload
def solve(problem: OptimalControlProblem, options: AicoOptions, init: Init = None,
          callback: IterationCallback | None = None) -> Plan[AicoInfo]: ...


def solve(problem: OptimalControlProblem, options: object, init: Init = None,
          callback: IterationCallback | None = None) -> Plan[Any]:
    """Solve ``problem`` with the planner that ``options`` belongs to (module docstring).

    Parameters
    ----------
    problem : OptimalControlProblem
        Dynamics, cost, initial state and bounds.
    options : RiccatiOptions, ILQGOptions or AicoOptions
        Selects the planner and holds its settings.
    init : Plan, array_like (T, n_u) or (X, U), optional
        Warm start: a previous plan, controls, or states and controls (each solver documents
        what it uses).
    callback : IterationCallback, optional
        ``callback(record)`` after every iteration with an
        :class:`~ocskills.control.info.IterationRecord`; returning ``True`` stops the planner
        (``plan.info.stop_reason == "callback"``).

    Returns
    -------
    Plan
        The plan with the solver's typed ``info`` record.

    Raises
    ------
    ConfigError
        ``problem`` is not an :class:`OptimalControlProblem`, or ``options`` is not the
        options of a known planner; and whatever the solver raises.
    """
    if not isinstance(problem, OptimalControlProblem):
        raise ConfigError(f"problem must be an OptimalControlProblem, got "
                          f"{type(problem).__name__}")
    solver = SOLVERS.get(type(options))
    if solver is None:
        valid = ", ".join(t.__name__ for t in SOLVERS)
        raise ConfigError(f"options must be one of {valid} (they choose the planner), got "
                          f"{type(options).__name__}")
    return solver(problem, options, init, callback)
