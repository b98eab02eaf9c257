r"""``ch10-balance2-single``: VIP-full vs VIP-diag vs CMA-ES on one push (Fig. 10.4).

Thesis ch. 10.5.1. The 2-link balancer is pushed at ``push_point`` (the hip; the thesis does
not say where, see the README) with ``F = force`` (25 N s) and learns the 21 template
parameters (:mod:`.balance_setup`) with 30 episodes per iteration:

- (a) ``vip_full`` (all ``sigma_d^2`` learned), ``vip_diag`` (fixed diagonal) and ``cmaes``
  (pycma), all at ``F = force``;
- (b) ``vip_diag_noisy`` and ``cmaes_noisy`` with ``F = force + eps``, ``eps ~ U[-force_noise,
  0]``: VIP is given the drawn force as its context, CMA-ES is not.

VIP's curves are the mean reward of its policy's mean at the test forces (``force`` in (a),
``n_test_forces`` forces evenly spaced in ``[force - force_noise, force]`` in (b)); CMA-ES'
are the largest reward of any episode so far (``cmaes_curve="best"``, the thesis' plot) or its
mean's test reward (``"mean"``). Each method's final policy is run once more on the model and in
MuJoCo at ``F = force``.

Metrics: ``final_reward_<method>`` (the median over the trials of the last evaluation),
``trial_time_vip_diag_s``, ``trial_time_vip_full_s`` (median wall time of one learning run [s])
and ``mujoco_reward_gap`` (largest ``|R_mujoco - R_model| / max(1, |R_model|)`` of the final
policies).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.ch10_vip.balance_figures import balance_figures, velocity_profiles
from ocskills.experiments.ch10_vip.balance_setup import (
    PUSH_POINTS,
    SEARCH_SCHEMA,
    VIP_BUDGET,
    aggregate_medians,
    balance2_task,
    balance2_templates,
    learn_cmaes,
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

METHODS = ("vip_full", "vip_diag", "cmaes", "vip_diag_noisy", "cmaes_noisy")

SCHEMA: Schema = {
    **SEARCH_SCHEMA,
    "push_point": Choice(tuple(PUSH_POINTS)),
    "force": Number(positive=True),
    "force_noise": Number(0.0, 1e3),
    "n_test_forces": Count(1, 1000),
    "cmaes_sigma": Number(positive=True),
    "cmaes_curve": Choice(("best", "mean")),
}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The five learning runs of one trial from the same seed (module docstring)."""
    task, templates = balance2_task(str(config["push_point"])), balance2_templates()
    space = template_space(templates)
    force, noise = float(config["force"]), float(config["force_noise"])
    contexts = BoxSpace([force - max(noise, 1e-3)], [force], names=["force"])
    fixed = np.array([[force]])
    noisy_tests = np.linspace(force - noise, force, int(config["n_test_forces"]))[:, None]

    def at_force(rng: np.random.Generator, n: int) -> np.ndarray:
        return np.full((n, 1), force)

    def with_noise(rng: np.random.Generator, n: int) -> np.ndarray:
        return force + rng.uniform(-noise, 0.0, (n, 1))

    runs: dict[str, dict[str, Any]] = {}
    for method in METHODS:
        draw, tests = (with_noise, noisy_tests) if method.endswith("noisy") else (at_force, fixed)
        if method.startswith("cmaes"):
            runs[method] = learn_cmaes(task, templates, config, draw, tests, seed)
        else:
            search = make_vip(space, contexts, config, "i", method == "vip_full", seed)
            runs[method] = learn_vip(search, task, templates, config, draw, tests, seed)
        final = np.asarray(runs[method]["final_params"])[-1]
        runs[method]["check"] = model_and_mujoco(task, templates, final, force,
                                                 template_starts(config),
                                                 float(config["torque_weight"]))
    key = {m: "best" if m.startswith("cmaes") and config["cmaes_curve"] == "best" else "reward"
           for m in METHODS}
    metrics = {f"final_reward_{m}": float(runs[m][key[m]][-1]) for m in METHODS}
    metrics.update(trial_time_vip_diag_s=runs["vip_diag"]["time_s"],
                   trial_time_vip_full_s=runs["vip_full"]["time_s"],
                   mujoco_reward_gap=max(reward_gap(r["check"]) for r in runs.values()))
    return {"metrics": metrics, "runs": runs, "curve_keys": key}


def figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, Any], out_dir: Path
) -> list[Path]:
    """Learning curves of (a) and (b), the final strategies at ``F = force``, Fig. 10.7."""
    return [*balance_figures(records, "ch10_balance2_single",
                             (("vip_full", "vip_diag", "cmaes"),
                              ("vip_diag_noisy", "cmaes_noisy")),
                             ("(a) F fixed", "(b) F with noise known to VIP"), out_dir),
            velocity_profiles(Path(out_dir) / "ch10_velocity_profiles.png")]


_BUDGET = {**VIP_BUDGET, "push_point": "hip", "force": 25.0, "force_noise": 2.5, "cmaes_sigma": 0.3,
           "cmaes_curve": "best", "popsize": 30}

register(
    Experiment(
        name="ch10-balance2-single",
        description="2-link balancing, one push: VIP-full vs VIP-diag vs CMA-ES (Fig. 10.4)",
        budgets={
            "smoke": {**_BUDGET, "trials": 1, "n_episodes": 60, "eval_every": 30,
                      "n_test_forces": 2, "popsize": 10, "n_history": 50, "n_iterations": 2,
                      "n_gradient_steps": 2},
            "default": {**_BUDGET, "trials": 2, "n_episodes": 900, "eval_every": 90,
                        "n_test_forces": 3, "n_history": 150},
            "paper": {**_BUDGET, "trials": 20, "n_episodes": 3000, "eval_every": 150,
                      "n_test_forces": 5, "n_history": 1000},
        },
        run_trial=run_trial,
        aggregate=aggregate_medians,
        make_figures=figures,
        schema=SCHEMA,
        check_config=check_config,
        reference={"final_reward_vip_full": "the best of the three (Fig. 10.4a)",
                   "final_reward_vip_diag": "about final_reward_cmaes",
                   "final_reward_cmaes": "about final_reward_vip_diag",
                   "final_reward_vip_diag_noisy": "about final_reward_vip_diag (Fig. 10.4b)",
                   "final_reward_cmaes_noisy": "no useful policy (Fig. 10.4b)",
                   "trial_time_vip_diag_s": 5400.0, "trial_time_vip_full_s": 36000.0},
        thesis_location="ch. 10.5.1 (Fig. 10.4)",
    )
)
