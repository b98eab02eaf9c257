"""``demo``: 4-link push recovery planned with AICO, verified in MuJoCo, next to LQR.

The main job of ``ocskills demo``. The 4-link humanoid of ch. 8.3.2 is pushed at the shoulder
(initial joint velocities of Table 8.6). AICO (Algorithm 2 of the ch. 8 appendix, with the
torque-limit extension eq. (8.17) and the joint ranges of Table 8.6 as limit costs) plans a
recovery on the symbolic CasADi model with a quadratic regulation cost; its time-varying
feedback law ``u_t = o_t + O_t x_t`` (eqs. (8.25), (8.26)) then runs on the model and on the
MuJoCo twin, and both episodes are scored with the extrinsic cost eq. (8.6). A discrete LQR
(python-control) on the exact linearization at the upright posture is the baseline. The thesis
notes (ch. 8.3.2) that linear control and AICO with a plain regulation cost fail for the 25 Ns
push; the demo shows where that happens on our model (a planner that does not converge is
reported, not hidden).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import control
import numpy as np

from ocskills.core.exceptions import OcskillsError
from ocskills.core.protocols import Policy
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.experiments.framework.registry import register
from ocskills.experiments.validation.control_problems import balance4_push_problem
from ocskills.experiments.validation.control_validation import plan_problem
from ocskills.tasks.balance4 import Balance4Push
from ocskills.tasks.base import rollout

#: Planning / control step [s] and AICO horizon [steps] (2 s; the last gains are held after).
DT, PLAN_STEPS = 0.02, 100


class LinearFeedback:
    """Time-invariant linear state feedback ``u = -K (x - x_ref)``."""

    def __init__(self, gain: np.ndarray, x_ref: np.ndarray) -> None:
        self.gain = gain
        self.x_ref = x_ref

    def act(self, x: np.ndarray, t: int) -> np.ndarray:
        """Control for state ``x`` (the rollout clips it to the torque limits)."""
        return -self.gain @ (x - self.x_ref)


#: LQR weights: angles [1/rad^2], velocities [s^2/rad^2]; controls are weighted by 1/u_max^2.
ANGLE_WEIGHT, VELOCITY_WEIGHT = 1e5, 10.0


def lqr_policy(task: Balance4Push) -> LinearFeedback:
    """Discrete LQR at the upright posture, ``Q = diag(1e5, 10)``, ``R = diag(1 / u_max^2)``.

    ``A, B`` are the exact Jacobians of the symbolic model's discrete step at ``x_r``.
    """
    x_ref = task.reference_state
    a, b = task.dynamics.jacobians(x_ref, np.zeros(task.n_u))
    n_q = task.n_x // 2
    q = np.diag(np.r_[np.full(n_q, ANGLE_WEIGHT), np.full(n_q, VELOCITY_WEIGHT)])
    r = np.diag(1.0 / task.control_bounds[1] ** 2)
    gain, _, _ = control.dlqr(a, b, q, r)
    return LinearFeedback(np.asarray(gain), x_ref)


def _episode(task: Balance4Push, policy: Any, seed: int) -> dict[str, Any]:
    runs = {b: rollout(task, policy, rng=seed, backend=b, noise=False)
            for b in ("symbolic", "mujoco")}
    sym, mj = runs["symbolic"].trajectory, runs["mujoco"].trajectory
    n = min(sym.n_steps, mj.n_steps) + 1
    return {
        "cost_model": runs["symbolic"].cost,
        "cost_mujoco": runs["mujoco"].cost,
        "fallen": float(mj.terminated),
        "state_gap": float(np.max(np.abs(sym.states[:n] - mj.states[:n]))),
        "model_states": sym.states.tolist(),
        "mujoco_states": mj.states.tolist(),
        "mujoco_controls": mj.controls.tolist(),
    }


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """For every push force: AICO plan and LQR, each run on the model and in MuJoCo."""
    record: dict[str, Any] = {"metrics": {}, "runs": []}
    for force in config["forces"]:
        task = Balance4Push(push=float(force), integrator="semi_implicit_euler", dt=DT,
                            duration=float(config["duration"]))
        tag = f"F{force:g}"
        run: dict[str, Any] = {"force": float(force), "dt": DT,
                               "limits": task.control_bounds[1].tolist(),
                               "joints": list(task.spec.joint_names)}
        try:
            plan = plan_problem(balance4_push_problem(float(force), PLAN_STEPS, DT), "aico")
            converged = plan.converged
        except OcskillsError as exc:  # a diverging plan is a finding, reported below
            plan, converged = None, False
            run["aico_error"] = str(exc)
        record["metrics"][f"aico_converged_{tag}"] = float(converged)
        policies: dict[str, Policy] = {"lqr": lqr_policy(task)}
        if plan is not None and converged:
            policies["aico"] = plan.policy()
        for name, policy in policies.items():
            ep = _episode(task, policy, seed)
            run[name] = ep
            for key in ("cost_model", "cost_mujoco", "fallen", "state_gap"):
                record["metrics"][f"{name}_{key}_{tag}"] = ep[key]
        record["runs"].append(run)
    return record


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """The single trial's metrics, plus the largest model-vs-MuJoCo state gap."""
    metrics = {k: float(v) for k, v in records[0]["metrics"].items()}
    metrics["max_state_gap"] = max(v for k, v in metrics.items() if "state_gap" in k)
    return metrics


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Joint angles and torques per push: AICO (solid) and LQR (dotted); MuJoCo runs."""
    runs = records[0]["runs"]
    fig = new_figure(figsize=(4.6 * len(runs), 7))
    for col, run in enumerate(runs):
        ax_q = fig.add_subplot(2, len(runs), col + 1)
        ax_u = fig.add_subplot(2, len(runs), len(runs) + col + 1)
        for name, style in (("aico", "-"), ("lqr", ":")):
            if name not in run:
                continue
            xs = np.asarray(run[name]["mujoco_states"])
            us = np.asarray(run[name]["mujoco_controls"])
            t = np.arange(xs.shape[0]) * run["dt"]
            for j, joint in enumerate(run["joints"]):
                ax_q.plot(t, xs[:, j], style, color=f"C{j}",
                          label=f"{joint} ({name.upper()})" if col == 0 else None)
                if us.size:
                    ax_u.plot(t[:-1], us[:, j] / run["limits"][j], style, color=f"C{j}")
        status = "" if "aico" in run else " (AICO did not converge)"
        ax_q.set_title(f"push F = {run['force']:g} Ns{status}", fontsize=9)
        ax_q.set_ylabel("joint angle [rad]")
        ax_u.set_ylabel("torque / torque limit")
        ax_u.set_xlabel("time [s]")
        for bound in (-1.0, 1.0):
            ax_u.axhline(bound, color="k", lw=0.8, ls="--")
        if col == 0:
            ax_q.legend(fontsize=6, ncol=2)
    fig.suptitle("4-link push recovery in MuJoCo: AICO plan (solid) vs LQR (dotted)")
    return [save_figure(fig, out_dir / "demo_balance4_push.png")]


register(
    Experiment(
        name="demo",
        description="4-link humanoid push recovery: AICO plan vs LQR, verified in MuJoCo",
        budgets={
            "smoke": {"trials": 1, "forces": [10.0], "duration": 1.0},
            "default": {"trials": 1, "forces": [5.0, 10.0, 25.0], "duration": 5.0},
            "paper": {"trials": 1, "forces": [5.0, 10.0, 15.0, 20.0, 25.0], "duration": 5.0},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        thesis_location="ch. 8.3.2 (Table 8.6 push, eq. (8.6) cost)",
    )
)
