r"""``ch8-balance4``: PMP vs DMP on the 4-link push balancing (thesis ch. 8.3.2, Figs. 8.6-8.11).

The robot (``balancer4``, Winter anthropometrics; ``models/README.md``) is pushed with
``F = 25 N s`` (``push_model="table"``: the initial velocities of Table 8.6; ``"shoulder"``: the
same push as an impulse at the shoulder of our model, :mod:`ocskills.tasks.balance4`), has the
torque limits 70/500/500/250 Nm, the joint ranges of Table 8.6 as fall conditions, control
noise ``sigma = 10 Nm`` and the extrinsic cost eq. (8.6). One trial = one seed of every learner:

- PMP-CMA: ``N = 2`` via-points (the second the upright target), 29 parameters within
  Table 8.7, CMA-ES in the unit cube with exploration 0.1, AICO planning at ``plan_dt``
  (default 20 ms; the law is held over two 10 ms control steps) with ``aico_iterations``
  sweeps (:mod:`ocskills.experiments.ch08_pmp.balance4.policies`);
- PMP-CMA on an LWR model learned in parallel from the executed roll-outs (ch. 8.2.3);
- DMP-CMA: Pastor DMP (Table 8.5; basis centers equally spaced in time, ``dmp_spacing``, as in
  ``ch8-viapoint``) tracked by inverse dynamics within the torque limits,
  ``theta = [w, k_pos, k_vel]`` in the Table 8.3 box, exploration 0.1, from zero weights;
- DMP-PI2: the same DMP with step-based noise on weights and gains.

Each candidate's cost is the mean over ``rollouts_per_eval`` noisy roll-outs. The final policy
of each learner (the search mean) is evaluated in ``eval_rollouts`` noisy roll-outs (100 as in
Figs. 8.7, 8.8), the PMP's and the DMP's also in MuJoCo with the same noise
(``mujoco_rollouts``), and re-targeted to the final arm angles of Fig. 8.10 (noise-free
roll-outs; success = the robot did not fall within ``duration``).

Metrics: ``best_*`` is the lowest, ``final_*_mean``/``_std`` the mean and standard deviation
over trials of the final policies' evaluated mean costs; ``*_success_rate`` the fraction of
evaluation roll-outs that kept balance for the whole episode; the generalization successes are
those of the best trial's policy (``*_mean``: average over trials); ``mujoco_cost_gap`` is
``|C_mujoco - C_model| / C_model`` of the best PMP's mean cost over the same noise draws.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import spawn_seeds
from ocskills.experiments.ch08_pmp.balance4.figures import make_figures
from ocskills.experiments.ch08_pmp.balance4.learning import (
    cost_stats,
    evaluate_policy,
    generalize,
    learn_dmp_cma,
    learn_dmp_pi2,
    learn_pmp,
)
from ocskills.experiments.ch08_pmp.balance4.policies import (
    DMP_TRACKERS,
    balance4_pmp_bounds,
    balance_dmp_config,
    check_name,
    make_balance_task,
    make_dmp_policy,
    make_pi2_dmp_policy,
)
from ocskills.experiments.framework.budget import config_flag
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
    check_at_most,
    machine_limit,
)
from ocskills.movement.dmp.primitive import BASIS_SPACINGS
from ocskills.tasks.balance4 import SCALAR_PUSH_MODELS, Balance4Push
from ocskills.tasks.options import duration_steps

#: Final arm targets of Fig. 8.10 [rad].
ARM_TARGETS = [3.0, 2.5, 2.0, 1.5, 1.0, 0.5, 0.0, -0.2, -0.4, -0.6]


def _summary(ev: Mapping[str, Any]) -> dict[str, float]:
    mean, std = cost_stats(ev["costs"])
    return {"cost_mean": mean, "cost_std": std,
            "success_rate": 1.0 - float(np.mean(ev["fallen"]))}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """One seed of PMP-CMA (known and learned model), DMP-CMA and DMP-PI2, then evaluations."""
    cfg = dict(config)
    task = make_balance_task(cfg)
    s_pmp, s_dmp, s_pi2, s_lrn, s_eval = spawn_seeds(seed, 5)
    n_eval, keep = int(cfg["eval_rollouts"]), int(cfg["plot_rollouts"])
    n_mj = int(cfg["mujoco_rollouts"])
    targets = list(cfg.get("arm_targets", ARM_TARGETS))

    def retarget(a: float) -> Balance4Push:
        return make_balance_task(cfg, arm_target=a)

    # PMP-CMA on the known model
    pmp_rec, pmp = learn_pmp(task, cfg, s_pmp)
    theta = np.asarray(pmp_rec["theta"])
    policy, planned = pmp.policy(theta)
    pmp_eval = evaluate_policy(task, policy, n_eval, s_eval, keep=keep)
    pmp_mj = evaluate_policy(task, policy, n_mj, s_eval, backend="mujoco")
    d1, g1 = pmp.via_point(theta)
    pmp_gen = generalize(retarget, lambda t: pmp.with_target(t).policy(theta)[0], targets)

    # DMP-CMA
    dmp_rec = learn_dmp_cma(task, cfg, s_dmp)
    w = np.asarray(dmp_rec["theta"])
    tracker = str(cfg.get("dmp_tracker", "id"))
    dmp_config = balance_dmp_config(cfg)
    dmp_pol = make_dmp_policy(task, w, tracker, dmp_config=dmp_config)
    dmp_eval = evaluate_policy(task, dmp_pol, n_eval, s_eval, keep=keep)
    dmp_mj = evaluate_policy(task, dmp_pol, n_mj, s_eval, backend="mujoco")
    dmp_gen = generalize(retarget, lambda t: make_dmp_policy(t, w, tracker, dmp_config=dmp_config),
                         targets)

    # DMP-PI2 (final mean, executed without exploration noise on the parameters)
    pi2_rec = learn_dmp_pi2(task, cfg, s_pi2)
    w_pi2 = np.asarray(pi2_rec["theta"])
    pi2_policy = make_pi2_dmp_policy(task, np.tile(w_pi2, (task.horizon, 1)), dmp_config)
    pi2_eval = evaluate_policy(task, pi2_policy, n_eval, s_eval)

    # PMP-CMA planning on the LWR model learned in parallel
    lrn_rec, lpmp = learn_pmp(task, cfg, s_lrn, learned_model=True)
    lrn_eval = evaluate_policy(task, lpmp.policy(np.asarray(lrn_rec["theta"]))[0], n_eval, s_eval)

    sweep = push_sweep(cfg, seed) if trial_index == 0 else []

    pm, dm, p2, lr = (_summary(e) for e in (pmp_eval, dmp_eval, pi2_eval, lrn_eval))
    sym_mj = float(np.mean(pmp_eval["costs"][:n_mj]))
    metrics = {
        "pmp_cost": pm["cost_mean"], "pmp_cost_std": pm["cost_std"],
        "pmp_success_rate": pm["success_rate"],
        "dmp_cost": dm["cost_mean"], "dmp_cost_std": dm["cost_std"],
        "dmp_success_rate": dm["success_rate"],
        "pi2_cost": p2["cost_mean"], "pi2_success_rate": p2["success_rate"],
        "pmp_learned_model_cost": lr["cost_mean"],
        "pmp_learned_model_success_rate": lr["success_rate"],
        "pmp_generalisation_successes": float(sum(pmp_gen["success"])),
        "dmp_generalisation_successes": float(sum(dmp_gen["success"])),
        "pmp_mujoco_cost": float(np.mean(pmp_mj["costs"])), "pmp_model_cost_same_noise": sym_mj,
        "pmp_mujoco_cost_gap": abs(float(np.mean(pmp_mj["costs"])) - sym_mj) / sym_mj,
        "dmp_mujoco_cost_gap": abs(float(np.mean(dmp_mj["costs"]))
                                   - float(np.mean(dmp_eval["costs"][:n_mj])))
        / float(np.mean(dmp_eval["costs"][:n_mj])),
        "pmp_final_planned": float(planned),
        "pmp_plan_failure_rate": pmp_rec["plan_failures"] / max(1, pmp_rec["plans"]),
        "pmp_learned_plan_failure_rate": lrn_rec["plan_failures"] / max(1, lrn_rec["plans"]),
    }
    return {
        "metrics": metrics,
        "curves": {"pmp": pmp_rec["curve"], "dmp": dmp_rec["curve"], "pi2": pi2_rec["curve"],
                   "pmp_learned": lrn_rec["curve"]},
        "theta": {"pmp": pmp_rec["theta"], "dmp": dmp_rec["theta"], "pi2": pi2_rec["theta"],
                  "pmp_learned": lrn_rec["theta"]},
        "via_point": {"d1": d1, "g1": g1.tolist()},
        "eval": {"pmp": pmp_eval, "dmp": dmp_eval},
        "generalisation": {"pmp": pmp_gen, "dmp": dmp_gen},
        "model_samples": lrn_rec.get("model_samples", 0),
        "push_sweep": sweep,
        "push_model": task.push_model,
        "push": float(cfg.get("push", 25.0)),
    }


def push_sweep(cfg: Mapping[str, Any], seed: int) -> list[dict[str, Any]]:
    """Diagnosis: PMP-CMA with the same budget at the smaller pushes ``cfg["push_sweep"]``.

    The sweep uses the run's ``push_model``; the push models in ``compare_push_models`` are also
    run at the full push (default: the other scalar model, so a Table 8.6 run also learns with
    the shoulder impulse of our model and vice versa). Each final policy is evaluated in
    ``sweep_eval_rollouts`` noisy roll-outs at its push.
    """
    own = str(cfg.get("push_model", "table"))
    runs = [(float(p), own) for p in cfg.get("push_sweep", [])]
    runs += [(float(cfg.get("push", 25.0)), str(m)) for m in cfg.get("compare_push_models", [])
             if m != own]
    out = []
    for k, (push, model) in enumerate(runs):
        task = make_balance_task({**cfg, "push": push}, push_model=model)
        s_learn, s_eval = spawn_seeds(seed + 1000 + k, 2)
        rec, pmp = learn_pmp(task, cfg, s_learn)
        ev = evaluate_policy(task, pmp.policy(np.asarray(rec["theta"]))[0],
                             int(cfg["sweep_eval_rollouts"]), s_eval)
        summary = _summary(ev)
        out.append({"push": push, "push_model": model, "cost": summary["cost_mean"],
                    "success_rate": summary["success_rate"], "curve": rec["curve"],
                    "plan_failure_rate": rec["plan_failures"] / max(1, rec["plans"])})
    return out


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """Best / mean / std over trials (module docstring)."""
    def col(key: str) -> np.ndarray:
        return np.array([float(r["metrics"][key]) for r in records])

    pmp, dmp, lrn = col("pmp_cost"), col("dmp_cost"), col("pmp_learned_model_cost")
    best_p, best_d = int(np.argmin(pmp)), int(np.argmin(dmp))
    bp, bd = records[best_p]["metrics"], records[best_d]["metrics"]
    sweep = {}
    own = str(config.get("push_model", "table"))
    for row in records[0].get("push_sweep", []):
        tag = f"F{row['push']:g}".replace(".", "_")
        if row["push_model"] != own:
            tag = f"{row['push_model']}_push_{tag}"
        sweep[f"sweep_pmp_cost_{tag}"] = float(row["cost"])
        sweep[f"sweep_pmp_success_rate_{tag}"] = float(row["success_rate"])
    return {
        **sweep,
        "best_pmp_cost": float(pmp.min()),
        "best_pmp_cost_std_rollouts": float(bp["pmp_cost_std"]),
        "best_dmp_cost": float(dmp.min()),
        "best_dmp_cost_std_rollouts": float(bd["dmp_cost_std"]),
        "final_pmp_cost_mean": float(pmp.mean()), "final_pmp_cost_std": float(pmp.std()),
        "final_dmp_cost_mean": float(dmp.mean()), "final_dmp_cost_std": float(dmp.std()),
        "final_pi2_cost_mean": float(col("pi2_cost").mean()),
        "pmp_success_rate": float(col("pmp_success_rate").mean()),
        "dmp_success_rate": float(col("dmp_success_rate").mean()),
        "pi2_success_rate": float(col("pi2_success_rate").mean()),
        "pmp_generalisation_successes": float(bp["pmp_generalisation_successes"]),
        "dmp_generalisation_successes": float(bd["dmp_generalisation_successes"]),
        "pmp_generalisation_successes_mean": float(col("pmp_generalisation_successes").mean()),
        "dmp_generalisation_successes_mean": float(col("dmp_generalisation_successes").mean()),
        "pmp_learned_model_final_cost_mean": float(lrn.mean()),
        "pmp_learned_model_final_cost_std": float(lrn.std()),
        "pmp_learned_model_success_rate": float(col("pmp_learned_model_success_rate").mean()),
        "mujoco_cost_gap": float(bp["pmp_mujoco_cost_gap"]),
        "dmp_mujoco_cost_gap": float(bd["dmp_mujoco_cost_gap"]),
        "pmp_plan_failure_rate": float(col("pmp_plan_failure_rate").mean()),
        "pmp_learned_plan_failure_rate": float(col("pmp_learned_plan_failure_rate").mean()),
        "episodes_pmp": float(records[0]["curves"]["pmp"]["episodes"][-1]),
        "episodes_dmp": float(records[0]["curves"]["dmp"]["episodes"][-1]),
        "episodes_pi2": float(records[0]["curves"]["pi2"]["episodes"][-1]),
    }


#: Memory of one simulated time step of a roll-out (state, control, cost) [bytes].
_STEP_BYTES = 256
#: Memory of one stored 5 s roll-out [bytes].
_ROLLOUT_BYTES = 500 * _STEP_BYTES
_PUSH = Number(0.0, 1e3)  # [N s]
_ITERATIONS = Count(1, 10**6)

SCHEMA: Schema = {
    "push": _PUSH,
    "noise_std": Number(0.0, 1e4),
    "dt": Number(positive=True, maximum=0.1),
    "plan_dt": Number(positive=True, maximum=1.0),
    "duration": Number(positive=True, maximum=3600.0),
    "aico_joint_limits": Flag(),
    "dmp_tracker": Choice(DMP_TRACKERS, "DMP tracker"),
    "pi2_popsize": Count(2, 10**4),
    "model_seed_rollouts": Count(1, item_bytes=_ROLLOUT_BYTES),
    "push_sweep": ListOf(_PUSH, 0, 100),
    "sweep_eval_rollouts": Count(1, item_bytes=_ROLLOUT_BYTES),
    "push_model": Choice(SCALAR_PUSH_MODELS, "push model"),
    "compare_push_models": ListOf(Choice(SCALAR_PUSH_MODELS), 0, 10),
    "dmp_spacing": Choice(BASIS_SPACINGS),
    "pmp_running_state_cost": Flag(),
    "aico_iterations": Count(1, 10**4),
    "pmp_iterations": _ITERATIONS,
    "pmp_popsize": Nullable(Count(2, 10**4)),
    "dmp_iterations": _ITERATIONS,
    "dmp_popsize": Nullable(Count(2, 10**4)),
    "pi2_iterations": _ITERATIONS,
    "rollouts_per_eval": Count(1, item_bytes=_ROLLOUT_BYTES),
    "eval_rollouts": Count(1, item_bytes=_ROLLOUT_BYTES),
    "plot_rollouts": Count(1, item_bytes=_ROLLOUT_BYTES),
    "mujoco_rollouts": Count(1, item_bytes=_ROLLOUT_BYTES),
    "arm_targets": ListOf(Number(-np.pi, np.pi), 1, 100),  # [rad]
}


def check_config(config: Mapping[str, Any]) -> None:
    """Refuse, before any work, the option values the trials cannot run.

    Each value is checked by :data:`SCHEMA` (before this); here the names and what ties the
    values together: ``plan_dt`` and ``duration`` multiples of ``dt``, ``duration`` a multiple
    of ``plan_dt``, long enough for the PMP's first phase and with at most as many steps as
    the machine's memory holds.
    """
    for model in [config.get("push_model", "table"), *config.get("compare_push_models", [])]:
        check_name("push model", model, SCALAR_PUSH_MODELS)
    push = config.get("push", 25.0)
    if isinstance(push, bool) or not isinstance(push, int | float) or not np.isfinite(push):
        raise ConfigError(f"push must be a finite number [N s], got {push!r}")
    check_name("DMP tracker", config.get("dmp_tracker", "id"), DMP_TRACKERS)
    balance_dmp_config(config)
    config_flag(config, "pmp_running_state_cost", True)
    dt, plan_dt = config.get("dt", 0.01), config.get("plan_dt", 0.02)
    duration = config.get("duration", 5.0)
    duration_steps("plan_dt", plan_dt, dt)
    steps = duration_steps("duration", duration, dt)
    duration_steps("duration", duration, plan_dt)
    balance4_pmp_bounds(float(duration), float(plan_dt))  # room for the first phase
    if steps > machine_limit(_STEP_BYTES):
        raise ConfigError(f"duration ({duration} s) has {steps} steps of dt, more than this "
                          f"machine's memory holds ({machine_limit(_STEP_BYTES)})")
    check_at_most(config, "plot_rollouts", "eval_rollouts")


def _figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
             out_dir: Path) -> list[Path]:
    return make_figures(records, metrics, out_dir)


_COMMON = {"push": 25.0, "noise_std": 10.0, "dt": 0.01, "plan_dt": 0.02,
           "aico_joint_limits": True, "dmp_tracker": "id", "pi2_popsize": 10,
           "model_seed_rollouts": 20, "push_sweep": [], "sweep_eval_rollouts": 20,
           "push_model": "table", "compare_push_models": ["table", "shoulder"],
           "dmp_spacing": "time", "pmp_running_state_cost": True}

register(
    Experiment(
        name="ch8-balance4",
        description="4-link push balancing (F = 25 Ns): PMP vs DMP, CMA-ES and PI2 (ch. 8.3.2)",
        budgets={
            "smoke": {**_COMMON, "trials": 1, "duration": 0.5, "aico_iterations": 3,
                      "pmp_iterations": 2, "pmp_popsize": 4, "dmp_iterations": 2,
                      "dmp_popsize": 4, "pi2_iterations": 2, "pi2_popsize": 3,
                      "rollouts_per_eval": 1, "eval_rollouts": 4, "plot_rollouts": 3,
                      "mujoco_rollouts": 2, "model_seed_rollouts": 2,
                      "arm_targets": [1.0, 0.0, -0.6], "push_sweep": [10.0],
                      "sweep_eval_rollouts": 2},
            "default": {**_COMMON, "trials": 2, "duration": 5.0, "aico_iterations": 10,
                        "pmp_iterations": 20, "pmp_popsize": None, "dmp_iterations": 40,
                        "dmp_popsize": None, "pi2_iterations": 60, "rollouts_per_eval": 3,
                        "eval_rollouts": 100, "plot_rollouts": 30, "mujoco_rollouts": 10,
                        "push_sweep": [10.0, 15.0, 20.0]},
            "paper": {**_COMMON, "trials": 20, "duration": 5.0, "aico_iterations": 30,
                      "pmp_iterations": 100, "pmp_popsize": None, "dmp_iterations": 1000,
                      "dmp_popsize": None, "pi2_iterations": 1500, "rollouts_per_eval": 10,
                      "eval_rollouts": 100, "plot_rollouts": 100, "mujoco_rollouts": 100,
                      "push_sweep": [10.0, 15.0, 20.0]},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=_figures,
        reference={
            "best_pmp_cost": 307.0, "best_dmp_cost": 568.0,
            "final_pmp_cost_mean": 451.0, "final_pmp_cost_std": 212.0,
            "final_dmp_cost_mean": 993.0, "final_dmp_cost_std": 449.0,
            "pi2_success_rate": 0.0,
            "pmp_generalisation_successes": 10.0, "dmp_generalisation_successes": 2.0,
            "pmp_learned_model_final_cost_mean": "same as PMP with the known model (Fig. 8.11)",
        },
        thesis_location="ch. 8.3.2, Figs. 8.6-8.11, Tables 8.5-8.7",
        check_config=check_config,
        schema=SCHEMA,
    )
)
