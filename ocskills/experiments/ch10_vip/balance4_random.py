r"""``ch10-balance4-random``: VIP on the 4-link balancer with random 4-D pushes (Figs. 10.5b, 10.6).

Thesis ch. 10.5.1. The 4-link balancer (``balance4-push`` with ``push_model="physical"``: the
context is the vector of horizontal impulses on shank, thigh, trunk and arm [N s], no control
noise) learns ``pi(w | f)`` of the 39 template parameters (22 + 17, in the box
:data:`BALANCE4_BOXES` ``[template_box]``) with VIP-diag and the I-projection, ``n_act = 10``,
``P_z = 1e5``; m1 starts at rest (``m1_start = "rest"``: the PD law brakes the push from the
first control step; README, "Velocity-profile templates"). Per trial ``n_pushes`` (16)
push vectors with a uniformly random direction and ``|f| = push_norm`` (25 N s) are drawn; each
episode takes one of them at random and adds ``U[-push_noise, push_noise]`` (2.5 N s) to each
component. The reward is that of ch. 10.5.1, ``-(2000 (T_fall - 5)^2 + 0.01 sum u^T u)`` (the
thesis states it for the 2-link task; we use it here too), with the fall ranges of Table 8.6.

Every ``eval_every`` episodes the policy's mean is run at the ``n_pushes`` vectors without noise:
``success`` is the fraction that keep balance for 5 s, ``reward`` the mean reward. Metrics:
``final_success_rate`` and ``final_reward`` (medians over the trials of the last evaluation;
thesis: "After 60000 episodes the agent was able to balance almost all experienced forces") and
``mujoco_reward_gap`` of the final policy at every push vector.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.core.seeding import make_rng
from ocskills.experiments.ch10_vip.balance_figures import balance_figures
from ocskills.experiments.ch10_vip.balance_setup import (
    SEARCH_SCHEMA,
    VIP_BUDGET,
    aggregate_medians,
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
from ocskills.movement.templates import VelocityTemplates, velocity_template_box
from ocskills.tasks.balance4 import Balance4Push

#: Parameter boxes of the 4-link templates (our choice; the thesis gives none), the budget key
#: ``template_box``: set-points [rad] and PD gains up to [Nm/rad], [Nm s/rad] per joint (ankle,
#: knee, hip, arm; torque limits 70 / 500 / 500 / 250 Nm). ``"wide"``: set-points across the
#: ranges of Table 8.6 (the box before issue 13's last part); ``"narrow"``: set-points near
#: upright and a third of the gains (CMA-ES at fixed pushes balances far longer in it, README).
BALANCE4_BOXES = {
    "wide": {"set_point_lower": (-0.7, 0.0, -1.9, -0.5),
             "set_point_upper": (0.7, 2.4, 0.05, 2.9),
             "kp_upper": (1000.0, 3000.0, 3000.0, 1500.0),
             "kd_upper": (200.0, 500.0, 500.0, 300.0)},
    "narrow": {"set_point_lower": (-0.3, 0.0, -0.8, -0.5),
               "set_point_upper": (0.3, 0.8, 0.05, 2.9),
               "kp_upper": (300.0, 1000.0, 1000.0, 500.0),
               "kd_upper": (60.0, 150.0, 150.0, 100.0)},
}

SCHEMA: Schema = {
    **SEARCH_SCHEMA,
    "n_pushes": Count(1, 10_000),
    "push_norm": Number(positive=True),
    "push_noise": Number(0.0, 1e3),
    "template_box": Choice(tuple(BALANCE4_BOXES)),
}


def balance4_templates(box_name: str = "narrow") -> VelocityTemplates:
    """m1 + m2 for the 4-link balancer (22 + 17 parameters), upright at ``q = 0``.

    ``box_name``: a key of :data:`BALANCE4_BOXES`. Upright is ``q = 0`` for every joint: the
    appendix's ``phi_4 = pi`` is the arm hanging down in its convention, our arm angle 0
    (Table 8.6's arm range [-0.6, 3] excludes pi).
    """
    box = BALANCE4_BOXES[box_name]
    lower, upper = velocity_template_box(box["set_point_lower"], box["set_point_upper"],
                                         box["kp_upper"], box["kd_upper"])
    return VelocityTemplates(np.zeros(4), lower, upper)


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """One VIP learning run on the trial's random push vectors (module docstring)."""
    task = Balance4Push(push_model="physical", noise_std=0.0,
                        push_norm=float(config["push_norm"]))
    templates = balance4_templates(str(config["template_box"]))
    pick = make_rng(seed)
    pushes = np.array([task.sample_context(pick) for _ in range(int(config["n_pushes"]))])
    noise = float(config["push_noise"])
    bound = task.push_norm + noise

    def draw(rng: np.random.Generator, n: int) -> np.ndarray:
        chosen = pushes[rng.integers(pushes.shape[0], size=n)]
        return chosen + rng.uniform(-noise, noise, chosen.shape)

    box = BoxSpace(np.full(4, -bound), np.full(4, bound), names=["shank", "thigh", "trunk", "arm"])
    search = make_vip(template_space(templates), box, config, "i", False, seed)
    run = learn_vip(search, task, templates, config, draw, pushes, seed)
    run["checks"] = [model_and_mujoco(task, templates, np.asarray(p), f, template_starts(config),
                                     float(config["torque_weight"]))
                     for p, f in zip(run["final_params"], pushes, strict=True)]
    metrics = {"final_success_rate": run["success"][-1], "final_reward": run["reward"][-1],
               "mujoco_reward_gap": max(reward_gap(c) for c in run["checks"])}
    return {"metrics": metrics, "runs": {"iproj": run}, "pushes": pushes.tolist()}


def figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, Any], out_dir: Path
) -> list[Path]:
    """Learning curve; the strategies of the first trial's policy at (up to) 4 push vectors."""
    checks = [(f"f = {np.round(c['context'], 1).tolist()}", c)
              for c in records[0]["runs"]["iproj"]["checks"][:4]]
    return balance_figures(records, "ch10_balance4_random", (("iproj",),),
                           ("4-link, random pushes |f| = 25 Ns",), out_dir, checks, success=True)


_BUDGET = {**VIP_BUDGET, "n_act": 10.0, "penalty": 1e5, "push_norm": 25.0, "push_noise": 2.5,
           "popsize": 30, "template_box": "narrow", "m1_start": "rest"}

register(
    Experiment(
        name="ch10-balance4-random",
        description="4-link balancing, 16 random 4-D pushes of 25 Ns: VIP-diag (Figs. 10.5b, 10.6)",
        budgets={
            "smoke": {**_BUDGET, "trials": 1, "n_episodes": 100, "eval_every": 50,
                      "n_pushes": 3, "popsize": 10, "n_history": 100, "n_iterations": 2,
                      "n_gradient_steps": 2},
            "default": {**_BUDGET, "trials": 1, "n_episodes": 1500, "eval_every": 150,
                        "n_pushes": 16, "n_history": 200},
            "paper": {**_BUDGET, "trials": 20, "n_episodes": 60_000, "eval_every": 1500,
                      "n_pushes": 16, "n_history": 2000},
        },
        run_trial=run_trial,
        aggregate=aggregate_medians,
        make_figures=figures,
        schema=SCHEMA,
        check_config=check_config,
        reference={"final_success_rate": "almost 1 after 60000 episodes (Fig. 10.5b)"},
        thesis_location="ch. 10.5.1 (Figs. 10.5b, 10.6)",
    )
)
