"""``control-validation``: the planners against Riccati, and their plans executed in MuJoCo.

1. **Linear-quadratic problems** (random stable and unstable affine systems, time-varying
   costs; half of them unstable): iLQG and AICO (Algorithm 2, ch. 8 appendix, no process noise)
   against the Riccati solution (:func:`ocskills.control.lq.riccati.solve_lq`); the metrics are the
   largest relative errors of the feedback gains, the trajectory and the cost.
2. **Swing-up** of the 1-link pendulum (|u| <= 5 Nm) and the 2-link pendulum (|u| <= 10 Nm) with
   iLQG (box-constrained backward pass) and AICO (torque-limit extension eq. (8.17)); each plan's
   feedback policy runs on the symbolic model and in MuJoCo: predicted, model and MuJoCo cost.
3. **4-link push recovery** (Table 8.6 velocities for F = 10 Ns, ch. 8.3.2 robot) with both
   planners, validated in MuJoCo (fallen = leaving the joint ranges of Table 8.6).

``torque_limit_violation`` is the largest torque outside the limits over every execution (must
be 0). The thesis gives no numbers for these checks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.control.aico.options import AicoOptions
from ocskills.control.dynamics.linear_dynamics import random_lq_problem
from ocskills.control.ilqg.options import ILQGOptions
from ocskills.control.lq.options import RiccatiOptions
from ocskills.control.plan import Plan
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.solve import solve
from ocskills.control.validation.execute import ExecutionReport, execute
from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.seeding import make_rng
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Choice, Count, ListOf, Schema
from ocskills.experiments.validation.control_problems import (
    ControlProblem,
    balance4_push_problem,
    clipped_lqr_controls,
    fallen,
    plan_ilqg,
    swingup_problem,
)
from ocskills.experiments.validation.control_validation_figures import make_figures
from ocskills.sim.twin import MujocoTwin

PLANNERS = ("ilqg", "aico")


def _or_nan(value: float | None) -> float:
    """A metric that was not measured is NaN (stored as null), never a passing 0."""
    return float("nan") if value is None else float(value)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def lq_errors(seed: int, horizon: int, unstable: bool) -> dict[str, float]:
    """Relative errors of iLQG and AICO against Riccati on one random LQ problem."""
    dyn, cost, x0 = random_lq_problem(seed, T=horizon, unstable=unstable)
    X0, U0 = np.zeros((horizon + 1, dyn.n_x)), np.zeros((horizon, dyn.n_u))
    problem = OptimalControlProblem(dyn, cost, x0)
    ref = solve(problem, RiccatiOptions(), init=(X0, U0))
    plans = {"ilqg": solve(problem, ILQGOptions(), init=U0),
             "aico": solve(problem, AicoOptions(process_noise=0.0, compute_beliefs=False))}
    out: dict[str, float] = {}
    for name, plan in plans.items():
        out[f"{name}_gain_err"] = _rel(plan.K, ref.K)
        out[f"{name}_affine_err"] = _rel(plan.k, ref.k)
        out[f"{name}_trajectory_err"] = _rel(plan.x, ref.x)
        out[f"{name}_cost_err"] = abs(cost.total(plan.x, plan.u) - ref.cost) / abs(ref.cost)
    return out


def plan_problem(problem: ControlProblem, planner: str) -> Plan:
    """Plan ``problem`` with iLQG or AICO (regulation problems start iLQG from clipped LQR)."""
    if planner == "ilqg":
        start = clipped_lqr_controls(problem) if problem.q_low is not None else None
        return plan_ilqg(problem, start)
    return solve(problem.optimal_control_problem(joint_limits=True),
                 AicoOptions(max_iter=300, compute_beliefs=False))


def validate(problem: ControlProblem, plan: Plan) -> ExecutionReport:
    """Run the plan's feedback policy on the model and in the MuJoCo twin (no noise)."""
    twin = MujocoTwin.from_spec(problem.spec, problem.dt, "euler")
    return execute(plan, problem.dynamics, problem.cost, twin=twin,
                   predicted_cost=problem.cost.total(plan.x, plan.u))


def _wrap(q: np.ndarray) -> np.ndarray:
    return (q + np.pi) % (2 * np.pi) - np.pi


def _execution_record(tag: str, problem: ControlProblem, plan: Plan,
                      report: ExecutionReport) -> tuple[dict[str, float], dict[str, Any]]:
    if report.mujoco is None:
        raise SolverError(f"{tag}: the execution report has no MuJoCo run")
    n = problem.spec.n_joints
    final = report.mujoco.states[-1]
    metrics = {
        f"{tag}_predicted_cost": _or_nan(report.predicted_cost),
        f"{tag}_model_cost": report.model_cost,
        f"{tag}_mujoco_cost": _or_nan(report.mujoco_cost),
        f"{tag}_cost_gap": _or_nan(report.cost_gap),
        f"{tag}_final_state_err": float(np.max(np.abs(np.r_[_wrap(final[:n]), final[n:]]))),
        f"{tag}_fallen": float(fallen(report.mujoco.states, problem)),
        f"{tag}_iterations": float(plan.iterations),
        f"{tag}_converged": float(plan.converged),
        f"{tag}_violation": max(report.applied_violation, report.commanded_violation),
    }
    traces = {
        "problem": problem.name, "dt": problem.dt, "joints": list(problem.spec.joint_names),
        "u_high": problem.u_high.tolist(), "cost_history": list(plan.cost_history),
        "model_states": report.model.states.tolist(),
        "mujoco_states": report.mujoco.states.tolist(),
        "mujoco_controls": report.mujoco.controls.tolist(),
    }
    return metrics, traces


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """LQ checks on ``lq_problems`` random problems, then swing-ups and the 4-link push."""
    rng = make_rng(seed)
    metrics: dict[str, float] = {}
    lq = [lq_errors(int(rng.integers(2**31)), int(config["lq_horizon"]), unstable=j % 2 == 1)
          for j in range(int(config["lq_problems"]))]
    for key in lq[0]:
        metrics[f"lq_{key}"] = max(e[key] for e in lq)
    problems = [swingup_problem(r, int(config["swingup_horizon"])) for r in config["swingup"]]
    problems.append(balance4_push_problem(10.0, int(config["push_horizon"])))
    traces: dict[str, Any] = {}
    for problem in problems:
        for planner in PLANNERS:
            plan = plan_problem(problem, planner)
            m, tr = _execution_record(f"{problem.name}_{planner}", problem, plan,
                                      validate(problem, plan))
            metrics.update(m)
            traces[f"{problem.name}_{planner}"] = tr
    record: dict[str, Any] = {"metrics": metrics, "lq": lq}
    if trial_index == 0:
        record["traces"] = traces
    return record


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """Worst case over trials, plus the headline metrics named by issue 3."""
    keys = records[0]["metrics"].keys()
    worst = {k: max(float(r["metrics"][k]) for r in records) for k in keys}
    out = dict(worst)
    out["lq_aico_gain_err"] = worst["lq_aico_gain_err"]
    out["lq_ilqg_gain_err"] = worst["lq_ilqg_gain_err"]
    out["swingup_model_cost"] = worst["pendulum-swingup_ilqg_model_cost"]
    out["swingup_mujoco_cost"] = worst["pendulum-swingup_ilqg_mujoco_cost"]
    out["torque_limit_violation"] = max(v for k, v in worst.items() if k.endswith("_violation"))
    out["max_cost_gap"] = max(v for k, v in worst.items() if k.endswith("_cost_gap"))
    return out


#: Memory of one planning step (states, controls, gains and their derivatives) [bytes].
_STEP_BYTES = 64 * 1024
#: The robots with a swing-up problem (:func:`.swingup_problem`).
SWINGUP_ROBOTS = ("pendulum", "double_pendulum")

SCHEMA: Schema = {
    "lq_problems": Count(1, item_bytes=1024),
    "lq_horizon": Count(2, item_bytes=_STEP_BYTES),
    "swingup": ListOf(Choice(SWINGUP_ROBOTS), 1, 10),
    "swingup_horizon": Count(2, item_bytes=_STEP_BYTES),
    "push_horizon": Count(2, item_bytes=_STEP_BYTES),
}


def check_config(config: Mapping[str, Any]) -> None:
    """Refuse a swing-up list without the pendulum (its costs are headline metrics)."""
    if "pendulum" not in config.get("swingup", ["pendulum"]):
        raise ConfigError(f"swingup must include 'pendulum' (the headline swing-up metrics come "
                          f"from it), got {config['swingup']!r}")


register(
    Experiment(
        name="control-validation",
        description="iLQG and AICO vs Riccati on LQ problems; swing-ups and a push in MuJoCo",
        budgets={
            "smoke": {"trials": 1, "lq_problems": 2, "lq_horizon": 20, "swingup": ["pendulum"],
                      "swingup_horizon": 100, "push_horizon": 60},
            "default": {"trials": 2, "lq_problems": 10, "lq_horizon": 40,
                        "swingup": ["pendulum", "double_pendulum"], "swingup_horizon": 100,
                        "push_horizon": 100},
            "paper": {"trials": 4, "lq_problems": 25, "lq_horizon": 60,
                      "swingup": ["pendulum", "double_pendulum"], "swingup_horizon": 100,
                      "push_horizon": 100},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        check_config=check_config,
        schema=SCHEMA,
        thesis_location="ch. 8 appendix (AICO, Algorithm 2); no thesis values",
    )
)
