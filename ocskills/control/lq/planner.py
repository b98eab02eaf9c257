"""Time-varying LQR of an :class:`~ocskills.control.problem.OptimalControlProblem`.

The dynamics are linearized (eq. (8.12)) and the cost expanded once along the initial
trajectory ``(X, U)``; the resulting LQ problem is solved exactly by the Riccati recursion of
:mod:`ocskills.control.lq.riccati`. On a linear-quadratic problem this is the optimum, whatever
the initial trajectory; otherwise it is one Gauss-Newton step around it.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.forward import rollout_open_loop
from ocskills.control.info import IterationCallback, IterationRecord, PhaseTimer, stop_requested
from ocskills.control.lq.info import RiccatiInfo
from ocskills.control.lq.options import RiccatiOptions
from ocskills.control.lq.riccati import solve_tvlqr
from ocskills.control.plan import Plan
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.warm_start import Init, warm_start
from ocskills.core.exceptions import ConfigError


def solve_riccati(
    problem: OptimalControlProblem,
    options: RiccatiOptions | None = None,
    init: Init = None,
    callback: IterationCallback | None = None,
) -> Plan[RiccatiInfo]:
    """The TV-LQR plan of ``problem`` around the initial trajectory (module docstring).

    Parameters
    ----------
    problem : OptimalControlProblem
        Without bounds (the Riccati recursion is unconstrained).
    options : RiccatiOptions, optional
        Noise of the reported expected cost.
    init : Plan, array_like (T, n_u) or (X, U), optional
        The expansion point: a plan's trajectory, a pair ``(X, U)``, or controls ``U`` rolled
        out from ``x0``; default ``U = 0`` rolled out.
    callback : IterationCallback, optional
        Called once (iteration 1, ``regularization = 0``, ``step = 1``).

    Returns
    -------
    Plan[RiccatiInfo]
        The optimal law and its noise-free trajectory (unbounded controls).

    Raises
    ------
    ConfigError
        The problem has finite control or state bounds.
    """
    opts = RiccatiOptions() if options is None else options
    if problem.has_control_bounds or problem.has_state_bounds:
        raise ConfigError("the Riccati solver takes no bounds; plan a bounded problem with "
                          "ILQGOptions or AicoOptions")
    start = warm_start(problem, init)
    timer = PhaseTimer()
    U = np.zeros((problem.T, problem.n_u)) if start.U is None else start.U
    t0 = time.perf_counter()
    X = rollout_open_loop(problem.dynamics, problem.x0, U) if start.X is None else start.X
    timer.add("forward", t0)
    t0 = time.perf_counter()
    lin = linearize_trajectory(problem.dynamics, X, U)
    timer.add("linearize", t0)
    t0 = time.perf_counter()
    model = problem.cost.quadratize(X, U)
    timer.add("cost_expansion", t0)
    t0 = time.perf_counter()
    plan = solve_tvlqr(lin.A, lin.B, lin.c, model, problem.x0, X, U, opts.process_noise,
                       opts.control_noise)
    timer.add("backward", t0)
    stopped = stop_requested(callback, IterationRecord(1, plan.cost, 0.0, 1.0, True,
                                                       timer.timings()))
    info = replace(plan.info, stop_reason="callback" if stopped else "solved",
                   timings=timer.timings(), calls=timer.calls())
    return replace(plan, info=info)
