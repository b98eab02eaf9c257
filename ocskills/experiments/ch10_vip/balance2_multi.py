r"""``ch10-balance2-multi``: I- vs M-projection on pushes ``F ~ U[0, 25]`` N s (Fig. 10.5a).

Thesis ch. 10.5.1. The 2-link balancer learns one conditional policy ``pi(w | F)`` of the 21
template parameters (:mod:`.balance_setup`) from pushes ``F ~ U[0, force_max]`` at
``push_point`` (the hip; the thesis does not say where, see the README) with VIP-diag
and the I-projection (``iproj``) or the M-projection (``mproj``); ``single`` is VIP-diag learnt
separately for each of the ``single_forces`` forces evenly spaced in ``[force_max /
single_forces, force_max]`` (2.5 ... 25 N s), each with the push ``F + U[-single_noise,
single_noise]`` known to it.

The recorded value every ``eval_every`` episodes is the mean reward ``-C`` at those forces: of
the conditional policy's mean for ``iproj`` and ``mproj``, and the average over the single-force
learners of each one's mean at its own force for ``single`` (the same number of episodes per
learner). The final policies are run once more on the model and in MuJoCo at each force.

Metrics: ``final_reward_<method>`` (the median over the trials of the last evaluation; thesis
-51.2 for the I-, -62.1 for the M-projection), ``trial_time_iproj_s`` (median wall time of
the I-projection's learning run [s]) and ``mujoco_reward_gap`` (largest ``|R_mujoco -
R_model| / max(1, |R_model|)`` of the final policies).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.ch10_vip.balance_figures import balance_figures
from ocskills.experiments.ch10_vip.balance_setup import (
    PUSH_POINTS,
    SEARCH_SCHEMA,
    VIP_BUDGET,
    aggregate_medians,
    balance2_task,
    balance2_templates,
    learn_vip,
    make_vip,
    model_and_mujoco,
    reward_gap,
    template_space,
    template_starts,
)
from ocskills.experiments.ch10_vip.vip_config import check_config
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Choice, Count, Number, Schema
from ocskills.learn.policy_search import BoxSpace

METHODS = ("iproj", "mproj", "single")

SCHEMA: Schema = {
    **SEARCH_SCHEMA,
    "push_point": Choice(tuple(PUSH_POINTS)),
    "force_max": Number(positive=True),
    "single_forces": Count(1, 100),
    "single_noise": Number(0.0, 1e3),
}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The three methods of one trial from the same seed (module docstring)."""
    task, templates = balance2_task(str(config["push_point"])), balance2_templates()
    space = template_space(templates)
    f_max, starts = float(config["force_max"]), template_starts(config)
    n_forces = int(config["single_forces"])
    forces = np.linspace(f_max / n_forces, f_max, n_forces)[:, None]

    def uniform(rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(0.0, f_max, (n, 1))

    runs: dict[str, dict[str, Any]] = {}
    for method in ("iproj", "mproj"):
        search = make_vip(space, BoxSpace([0.0], [f_max], names=["force"]), config,
                          method[0], False, seed)
        runs[method] = learn_vip(search, task, templates, config, uniform, forces, seed)
    noise = float(config["single_noise"])
    singles = []
    for i, f in enumerate(forces[:, 0]):
        def near(rng: np.random.Generator, n: int, f: float = float(f)) -> np.ndarray:
            return f + rng.uniform(-noise, noise, (n, 1))

        box = BoxSpace([f - max(noise, 1e-3)], [f + max(noise, 1e-3)], names=["force"])
        search = make_vip(space, box, config, "i", False, seed + 1000 * (i + 1))
        singles.append(learn_vip(search, task, templates, config, near, forces[i:i + 1],
                                 seed + 1000 * (i + 1)))
    runs["single"] = {"episodes": singles[0]["episodes"],
                      "reward": np.mean([s["reward"] for s in singles], axis=0).tolist(),
                      "final_params": [s["final_params"][0] for s in singles],
                      "time_s": float(sum(s["time_s"] for s in singles))}
    for run in runs.values():
        run["checks"] = [model_and_mujoco(task, templates, np.asarray(p), float(f), starts,
                                        float(config["torque_weight"]))
                         for p, f in zip(run["final_params"], forces[:, 0], strict=True)]
    metrics = {f"final_reward_{m}": float(runs[m]["reward"][-1]) for m in METHODS}
    metrics.update(trial_time_iproj_s=runs["iproj"]["time_s"],
                   mujoco_reward_gap=max(reward_gap(c) for r in runs.values() for c in r["checks"]))
    return {"metrics": metrics, "runs": runs, "forces": forces[:, 0].tolist()}


def figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, Any], out_dir: Path
) -> list[Path]:
    """Learning curves of the three methods; the I-projection's strategies per force."""
    checks = [(f"F = {c['context'][0]:.3g} Ns", c) for c in records[0]["runs"]["iproj"]["checks"]]
    return balance_figures(records, "ch10_balance2_multi", (METHODS,),
                           ("F ~ U[0, 25] Ns",), out_dir, checks)


_BUDGET = {**VIP_BUDGET, "push_point": "hip", "force_max": 25.0, "single_noise": 1.25,
           "popsize": 30}

register(
    Experiment(
        name="ch10-balance2-multi",
        description="2-link balancing, F ~ U[0, 25] Ns: I- vs M-projection vs VIP-single "
                    "(Fig. 10.5a)",
        budgets={
            "smoke": {**_BUDGET, "trials": 1, "n_episodes": 60, "eval_every": 30,
                      "single_forces": 2, "popsize": 10, "n_history": 50, "n_iterations": 2,
                      "n_gradient_steps": 2},
            "default": {**_BUDGET, "trials": 2, "n_episodes": 600, "eval_every": 150,
                        "single_forces": 4, "n_history": 150},
            "paper": {**_BUDGET, "trials": 20, "n_episodes": 3000, "eval_every": 150,
                      "single_forces": 10, "n_history": 1000},
        },
        run_trial=run_trial,
        aggregate=aggregate_medians,
        make_figures=figures,
        schema=SCHEMA,
        check_config=check_config,
        reference={"final_reward_iproj": -51.2, "final_reward_mproj": -62.1,
                   "final_reward_single": "slightly below final_reward_iproj (Fig. 10.5a)"},
        thesis_location="ch. 10.5.1 (Fig. 10.5a)",
    )
)
