r"""``demo``: a PMP learned with CMA-ES balances a push that LQR and plain AICO cannot.

The main job of ``ocskills demo`` (thesis ch. 8.2, 8.3.2). The 4-link humanoid (``balancer4``)
is pushed by a horizontal impulse ``F`` at the shoulder (``push_model="shoulder"``,
:mod:`ocskills.tasks.balance4`), has the torque limits 70/500/500/250 Nm, the joint ranges of
Table 8.6 as fall conditions, control noise ``sigma = 10 Nm`` and the extrinsic cost eq. (8.6).
Three controllers recover from the push:

- LQR on the exact linearization at upright (:mod:`ocskills.experiments.demo.baselines`);
- plain AICO: the planner with a hand-set regulation cost to upright;
- the PMP (ch. 8.2; two via-points, the second the upright target; the 29 parameters of
  eq. (8.4) within Table 8.7) whose parameters CMA-ES learns *within the demo* (exploration 0.1
  of the unit cube, each candidate planned once by AICO and scored by ``rollouts_per_eval``
  noisy roll-outs; :func:`~ocskills.experiments.ch08_pmp.balance4.learning.learn_pmp`).

Each final policy runs ``eval_rollouts`` noisy episodes on the symbolic CasADi model and the
same episodes (same noise draws) in the MuJoCo twin. Metrics per controller ``c`` in
``lqr``, ``aico``, ``pmp``: ``c_cost_model`` / ``c_cost_mujoco`` (mean eq. (8.6) cost),
``c_cost_gap`` (``|C_mujoco - C_model| / C_model``), ``c_success_rate`` (fraction of MuJoCo
episodes standing for the whole ``duration``); ``aico_converged``, ``pmp_planned`` (the final
parameters planned), ``pmp_plan_failure_rate`` (during learning), ``pmp_episodes`` (learning
episodes), ``max_cost_gap`` and ``mujoco_agrees`` (1 if ``max_cost_gap`` is within
:data:`COST_GAP_TOLERANCE`; a larger gap is a reported failure of the MuJoCo check).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Policy
from ocskills.core.seeding import spawn_seeds
from ocskills.experiments.ch08_pmp.balance4.learning import evaluate_policy, learn_pmp
from ocskills.experiments.ch08_pmp.balance4.policies import (
    balance4_pmp_bounds,
    make_balance_task,
)
from ocskills.experiments.demo.baselines import hold_ratio, lqr_policy, plain_aico_policy
from ocskills.experiments.demo.figures import make_figures
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import (
    Choice,
    Count,
    Flag,
    ListOf,
    Nullable,
    Number,
    Schema,
)
from ocskills.tasks.balance4 import SCALAR_PUSH_MODELS, Balance4Push

#: Controllers in the order of the tables and figures.
CONTROLLERS = ("lqr", "aico", "pmp")
#: Largest relative model-vs-MuJoCo cost gap that counts as agreement (same RK4 step on both).
COST_GAP_TOLERANCE = 1e-9


def _evaluate(task: Balance4Push, policy: Policy, n: int, seed: int) -> dict[str, Any]:
    """``n`` noisy episodes on the model and in MuJoCo (same draws); MuJoCo's first one kept."""
    sym = evaluate_policy(task, policy, n, seed)
    mj = evaluate_policy(task, policy, n, seed, backend="mujoco", keep=1, stride=1)
    c_sym, c_mj = float(np.mean(sym["costs"])), float(np.mean(mj["costs"]))
    return {
        "metrics": {"cost_model": c_sym, "cost_mujoco": c_mj,
                    "cost_gap": abs(c_mj - c_sym) / c_sym,
                    "success_rate": 1.0 - float(np.mean(mj["fallen"]))},
        "model_costs": sym["costs"], "mujoco_costs": mj["costs"], "fallen": mj["fallen"],
        "t": mj["t"], "q": mj["q"][0], "u": mj["u"][0],
    }


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """LQR, plain AICO and the PMP learned here, each on the model and in MuJoCo."""
    cfg = dict(config)
    task = make_balance_task(cfg)
    s_learn, s_eval = spawn_seeds(seed, 2)
    n_eval = int(cfg["eval_rollouts"])
    plain = plain_aico_policy(task, float(cfg["plan_dt"]), int(cfg["aico_max_iter"]))
    learned, pmp = learn_pmp(task, cfg, s_learn)
    pmp_law, planned = pmp.policy(np.asarray(learned["theta"]))
    policies: dict[str, Policy] = {"lqr": lqr_policy(task), "aico": plain.policy,
                                   "pmp": pmp_law}
    runs = {name: _evaluate(task, policies[name], n_eval, s_eval) for name in CONTROLLERS}
    metrics = {f"{name}_{key}": value for name in CONTROLLERS
               for key, value in runs[name]["metrics"].items()}
    d1, g1 = pmp.via_point(np.asarray(learned["theta"]))
    metrics.update({
        "aico_converged": float(plain.converged),
        "pmp_planned": float(planned),
        "pmp_plan_failure_rate": learned["plan_failures"] / max(1, learned["plans"]),
        "pmp_episodes": float(learned["curve"]["episodes"][-1]),
    })
    return {
        "metrics": metrics, "runs": runs, "curve": learned["curve"], "theta": learned["theta"],
        "via_point": {"d1": d1, "g1": g1.tolist()}, "aico_error": plain.error,
        "limits": task.control_bounds[1].tolist(), "joints": list(task.spec.joint_names),
        "push": float(cfg["push"]), "duration": task.duration, "dt": task.dt,
        "filmstrip_times": [float(t) for t in cfg["filmstrip_times"]],
    }


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """The trial's metrics (one trial), the largest model-vs-MuJoCo gap and its verdict."""
    metrics = {k: float(v) for k, v in records[0]["metrics"].items()}
    metrics["max_cost_gap"] = max(metrics[f"{c}_cost_gap"] for c in CONTROLLERS)
    metrics["mujoco_agrees"] = float(metrics["max_cost_gap"] <= COST_GAP_TOLERANCE)
    return metrics


SCHEMA: Schema = {
    "push_model": Choice(SCALAR_PUSH_MODELS, kind="push model"),
    "push": Number(positive=True, maximum=100.0),  # [N s]
    "duration": Number(positive=True, maximum=20.0),  # [s]
    "dt": Number(positive=True, maximum=0.1),  # [s]
    "plan_dt": Number(positive=True, maximum=0.5),  # [s]
    "noise_std": Number(positive=True, maximum=100.0),  # [Nm]
    "aico_joint_limits": Flag(),
    "pmp_running_state_cost": Flag(),
    "aico_iterations": Count(1, 1000),
    "aico_max_iter": Count(1, 1000),
    "pmp_iterations": Count(1, 1000),
    "pmp_popsize": Nullable(Count(2, 1000)),
    "rollouts_per_eval": Count(1, 100),
    "eval_rollouts": Count(1, 1000),
    "filmstrip_times": ListOf(Number(minimum=0.0), min_len=1, max_len=50),  # [s]
}


def check_config(config: Mapping[str, Any]) -> None:
    """Refuse, before any work, budget values the demo cannot run together.

    The values themselves are checked by :data:`SCHEMA`; here what ties them together.
    """
    duration, dt, plan_dt = (float(config[k]) for k in ("duration", "dt", "plan_dt"))
    hold_ratio(plan_dt, dt)
    balance4_pmp_bounds(duration, plan_dt)  # room for the PMP's first phase (Table 8.7)
    if config.get("trials", 1) != 1:
        raise ConfigError(f"the demo runs one trial, got trials = {config.get('trials')!r}")
    late = [t for t in config["filmstrip_times"] if t > duration]
    if late:
        raise ConfigError(f"filmstrip_times must lie in [0, duration = {duration:g}] s, "
                          f"got {late[0]!r}")


_COMMON = {"trials": 1, "push_model": "shoulder", "push": 18.0, "noise_std": 10.0, "dt": 0.01,
           "plan_dt": 0.02, "aico_joint_limits": True, "pmp_running_state_cost": True}

register(
    Experiment(
        name="demo",
        description="4-link push recovery: a PMP learned with CMA-ES stands where LQR and "
                    "plain AICO fall, verified in MuJoCo",
        budgets={
            "smoke": {**_COMMON, "duration": 0.5, "aico_iterations": 3, "aico_max_iter": 10,
                      "pmp_iterations": 2, "pmp_popsize": 4, "rollouts_per_eval": 1,
                      "eval_rollouts": 2, "filmstrip_times": [0.0, 0.25, 0.5]},
            "default": {**_COMMON, "duration": 3.0, "aico_iterations": 10, "aico_max_iter": 100,
                        "pmp_iterations": 15, "pmp_popsize": None, "rollouts_per_eval": 2,
                        "eval_rollouts": 20,
                        "filmstrip_times": [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0]},
            "paper": {**_COMMON, "duration": 5.0, "aico_iterations": 10, "aico_max_iter": 300,
                      "pmp_iterations": 30, "pmp_popsize": None, "rollouts_per_eval": 3,
                      "eval_rollouts": 100,
                      "filmstrip_times": [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0]},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        reference={
            "lqr_success_rate": "(linear) balancing control fails (ch. 8.3.2, 25 Ns push)",
            "aico_success_rate": "AICO with the extrinsic cost fails (ch. 8.3.2)",
            "pmp_success_rate": "the learned PMP balances (ch. 8.3.2, Figs. 8.7, 8.8)",
            "pmp_cost_model": "best 307, mean 451 +- 212 (Table 8.6 push, 5 s)",
        },
        thesis_location="ch. 8.2, 8.3.2 (eqs. (8.4), (8.6), Tables 8.6, 8.7)",
        check_config=check_config,
        schema=SCHEMA,
    )
)
