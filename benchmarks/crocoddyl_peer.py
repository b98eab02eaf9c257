r"""The benchmark peer: crocoddyl 3.1.0 ``SolverBoxFDDP`` on the same problem (extra ``bench``).

The problem is rebuilt from the Pinocchio model of the same URDF:
``DifferentialActionModelFreeFwdDynamics`` with ``ActuationModelFull`` and a ``CostModelSum`` of
``ResidualModelState`` and ``ResidualModelControl`` terms with ``ActivationModelWeightedQuad``,
integrated by ``IntegratedActionModelEuler(dt)`` (semi-implicit: ``v' = v + dt a``,
``q' = q + dt v'``), with the torque limits as ``u_lb``/``u_ub`` of the running models.
crocoddyl weights a residual as ``0.5 r^T W r`` and scales running costs by ``dt``; our costs
have no factor 1/2 and include ``dt`` in ``Q`` and ``R``, hence ``W = 2 Q / dt`` (and ``2 R / dt``)
and, for the unscaled terminal model (``dt = 0``), ``W_T = 2 Q_T``. Before solving,
:func:`check_crocoddyl_problem` verifies that crocoddyl's next states, Jacobians and total cost
equal ours.
"""

from __future__ import annotations

import importlib
import time
from types import ModuleType
from typing import Any

import numpy as np
from bench_problem import BenchProblem, FloatArray, Run

from ocskills.core.exceptions import MissingDependencyError, ModelError
from ocskills.robots.catalog import robot_spec


def load_crocoddyl() -> ModuleType:
    """Import crocoddyl (extra ``bench``) or raise :class:`MissingDependencyError`."""
    try:
        return importlib.import_module("crocoddyl")
    except ImportError as exc:
        raise MissingDependencyError("crocoddyl", "bench") from exc


def _cost_model(croc: ModuleType, state: Any, nu: int, wx: FloatArray,
                wu: FloatArray | None) -> Any:
    """``0.5 (x^T diag(wx) x + u^T diag(wu) u)``, crocoddyl's weighted-residual convention."""
    costs = croc.CostModelSum(state, nu)
    x_res = croc.ResidualModelState(state, np.zeros(state.nx), nu)
    costs.addCost("state", croc.CostModelResidual(
        state, croc.ActivationModelWeightedQuad(wx), x_res), 1.0)
    if wu is not None:
        u_res = croc.ResidualModelControl(state, nu)
        costs.addCost("control", croc.CostModelResidual(
            state, croc.ActivationModelWeightedQuad(wu), u_res), 1.0)
    return costs


def build_crocoddyl_problem(croc: ModuleType, problem: BenchProblem) -> Any:
    """The benchmark as a crocoddyl ``ShootingProblem`` on the Pinocchio model of the URDF.

    Weights: crocoddyl's running cost is ``dt * 0.5 r^T W r``, so ``W = 2 Q / dt`` (and
    ``2 R / dt``); the terminal model (``dt = 0``) is not scaled, ``W_T = 2 Q_T``.
    """
    from ocskills.numeric.pinocchio_model import PinocchioModel

    dt = problem.config.dt
    model = PinocchioModel.from_spec(robot_spec(problem.config.robot)).model
    state = croc.StateMultibody(model)
    actuation = croc.ActuationModelFull(state)
    nu = actuation.nu
    running_diff = croc.DifferentialActionModelFreeFwdDynamics(
        state, actuation, _cost_model(croc, state, nu, 2.0 * problem.Q / dt, 2.0 * problem.R / dt))
    terminal_diff = croc.DifferentialActionModelFreeFwdDynamics(
        state, actuation, _cost_model(croc, state, nu, 2.0 * problem.Q_final, None))
    running = croc.IntegratedActionModelEuler(running_diff, dt)
    running.u_lb, running.u_ub = -problem.u_limit, problem.u_limit
    terminal = croc.IntegratedActionModelEuler(terminal_diff, 0.0)
    shooting = croc.ShootingProblem(problem.x0, [running] * problem.config.horizon, terminal)
    check_crocoddyl_problem(running, shooting, problem)
    return shooting


def check_crocoddyl_problem(running: Any, shooting: Any, problem: BenchProblem) -> None:
    """Raise :class:`ModelError` unless crocoddyl's dynamics and cost equal ours (1e-9).

    Guards against a mismatched crocoddyl/Pinocchio pair, which computes wrong dynamics
    silently (DESIGN.md), and against a wrong weight conversion.
    """
    data = running.createData()
    X, U = problem.X0, problem.U0
    for t in range(0, X.shape[0] - 1, max(1, (X.shape[0] - 1) // 5)):
        running.calc(data, X[t], U[t])
        running.calcDiff(data, X[t], U[t])
        A, B = problem.dynamics.jacobians(X[t], U[t])
        err = max(float(np.max(np.abs(data.xnext - X[t + 1]))),
                  float(np.max(np.abs(data.Fx - A))),
                  float(np.max(np.abs(np.reshape(data.Fu, B.shape) - B))))  # nu = 1: (n_x,)
        if err > 1e-9:
            raise ModelError(f"crocoddyl's dynamics differ from ours by {err:.3g} at step "
                             f"{t}; use crocoddyl 3.1.0 with pin 3.8.0")
    ours = problem.cost.total(X, U)
    theirs = float(shooting.calc(list(X), list(U)))
    if abs(theirs - ours) > 1e-9 * abs(ours):
        raise ModelError(f"crocoddyl's cost {theirs!r} of the initial guess differs from ours "
                         f"{ours!r}: check the weight conversion")


def _history_callback(croc: ModuleType, history: list[float]) -> Any:
    class CostHistory(croc.CallbackAbstract):  # type: ignore[name-defined]
        def __init__(self) -> None:
            croc.CallbackAbstract.__init__(self)

        def __call__(self, solver: Any) -> None:
            history.append(float(solver.cost))

    return CostHistory()


#: crocoddyl stop-watch names per phase (``SolverDDP::calcDiff`` includes the cost derivatives).
CROCODDYL_PHASES = {"linearize": "SolverDDP::calcDiff", "backward": "SolverDDP::backwardPass",
                    "forward": "SolverDDP::tryStep"}


def run_crocoddyl(problem: BenchProblem, *, profile: bool = False) -> Run:
    """BoxFDDP from the shared (feasible) initial guess; phases from crocoddyl's profiler."""
    croc = load_crocoddyl()
    shooting = build_crocoddyl_problem(croc, problem)
    solver = croc.SolverBoxFDDP(shooting)
    history = [problem.cost.total(problem.X0, problem.U0)]
    solver.setCallbacks([_history_callback(croc, history)])
    if profile:
        croc.stop_watch_reset_all()
        croc.enable_profiler()
    try:
        start = time.perf_counter()
        converged = bool(solver.solve(list(problem.X0), list(problem.U0),
                                      problem.config.max_iter, True, 1e-9))
        wall = time.perf_counter() - start
    finally:
        if profile:
            croc.disable_profiler()
    phases: dict[str, float] = {}
    if profile:  # stop-watch times are in ms
        phases = {k: float(croc.stop_watch_get_total_time(v)) / 1e3
                  for k, v in CROCODDYL_PHASES.items()}
        wall = float(croc.stop_watch_get_total_time("SolverFDDP::solve")) / 1e3
    return Run(np.array(solver.xs), np.array(solver.us), len(history) - 1, converged,
               float(solver.cost), history, wall, phases)
