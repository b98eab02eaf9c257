r"""``ch10-cannon``: VIP with the I- and the M-projection against CRKR on the cannon (Fig. 10.3).

Thesis ch. 10.5. Each trial learns the cannon task (context ``[d, f]``, parameters ``[alpha,
v]``, cost ``20 (x^* - d)^2``) with three contextual searches from the same seed: VIP with the
I-projection (``iproj``), VIP with the M-projection (``mproj``) and CRKR (``crkr``). Every
``eval_every`` learning episodes the policy mean is evaluated on ``n_test_contexts`` random
contexts drawn once per trial; the recorded value is the mean miss distance ``|x^* - d|`` [m].
With ``fd_episodes > 0`` the finite-difference policy gradient with fixed basis functions
(``fd``, :mod:`.cannon_fd`) runs after them for that many episodes (the thesis: about 1e5).

Metrics: ``final_distance_<method>``, the median over the trials of the last evaluation's mean
miss distance (the thesis reports medians over 20 trials: 0.08 m I-projection, 0.26 m
M-projection, CRKR worse than the M-projection), and ``final_distance_fd`` if ``fd`` ran.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.core.seeding import make_rng
from ocskills.experiments.ch10_vip.cannon_fd import learn_fd
from ocskills.experiments.ch10_vip.figures import cannon_figures
from ocskills.experiments.ch10_vip.vip_config import VIP_SCHEMA, check_config, vip_settings
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Count, Number, Schema
from ocskills.learn.policy_search import CRKR, VIP, BoxSpace
from ocskills.learn.policy_search.contextual import ContextualPolicySearch
from ocskills.tasks.cannon import CannonTask

METHODS = ("iproj", "mproj", "crkr")

#: Budget values: episodes, evaluation, VIP's settings (Algorithm 3) and CRKR's.
SCHEMA: Schema = {
    **VIP_SCHEMA,
    "n_test_contexts": Count(1, 10_000),
    "crkr_bandwidth": Number(positive=True),
    "crkr_ridge": Number(positive=True),
    "crkr_cost_scale": Number(positive=True),
    "fd_episodes": Count(0, 10_000_000),
    "fd_centers": Count(1, 100),
    "fd_width": Number(positive=True),
    "fd_perturbation": Number(positive=True),
    "fd_learning_rate": Number(positive=True),
    "fd_contexts": Count(1, 10_000),
}


def make_search(
    method: str, task: CannonTask, config: Mapping[str, Any], seed: int
) -> ContextualPolicySearch:
    """The search ``method`` (one of :data:`METHODS`) for the cannon, from the budget."""
    space = BoxSpace(*task.param_bounds, names=["angle", "speed"])
    contexts = BoxSpace(*task.context_bounds, names=["distance", "wind"])
    if method == "crkr":
        return CRKR(space, 2, context_space=contexts, bandwidth=float(config["crkr_bandwidth"]),
                    ridge=float(config["crkr_ridge"]),
                    cost_scale=float(config["crkr_cost_scale"]), popsize=int(config["popsize"]),
                    n_history=int(config["n_history"]), seed=seed)
    settings = vip_settings(config, "i" if method == "iproj" else "m")
    return VIP(space, 2, context_space=contexts, settings=settings,
               popsize=int(config["popsize"]), n_history=int(config["n_history"]), seed=seed)


def miss_distance(task: CannonTask, contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
    """``|x^* - d|`` [m] per row."""
    return np.abs(task.impact_position(contexts, params) - contexts[:, 0])


def learning_run(
    method: str, task: CannonTask, config: Mapping[str, Any], tests: np.ndarray, seed: int
) -> dict[str, Any]:
    """One method's learning curve: mean test miss distance every ``eval_every`` episodes."""
    search = make_search(method, task, config, seed)
    rng = make_rng(seed + 1)
    episodes, distances = [0], [float(np.mean(miss_distance(task, tests, search.mean(tests))))]
    for k in range(int(config["n_episodes"]) // search.popsize):
        s = task.sample_context(rng, search.popsize)
        w = search.ask(s)
        search.tell(s, w, task.cost(s, w))
        used = (k + 1) * search.popsize
        if used % int(config["eval_every"]) == 0:
            episodes.append(used)
            distances.append(float(np.mean(miss_distance(task, tests, search.mean(tests)))))
    return {"episodes": episodes, "distance": distances,
            "final_params": search.mean(tests).tolist()}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The three methods from one seed, evaluated on the same fixed test contexts."""
    task = CannonTask()
    tests = task.sample_context(make_rng(seed), int(config["n_test_contexts"]))
    runs = {m: learning_run(m, task, config, tests, seed) for m in METHODS}
    if int(config["fd_episodes"]) > 0:  # after the others: their random streams are unchanged
        runs["fd"] = learn_fd(task, config, tests, seed)
    return {"metrics": {f"final_distance_{m}": r["distance"][-1] for m, r in runs.items()},
            "runs": runs, "tests": tests.tolist()}


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Medians over the trials (the thesis' statistic)."""
    return {k: float(np.median([r["metrics"][k] for r in records])) for k in records[0]["metrics"]}


_VIP = {"n_iterations": 10, "n_gradient_steps": 10, "n_act": 5.0, "penalty": 10.0,
        "penalty_reference": "none", "target_weights": "v", "start_from_target": True,
        "rho_scale": 1.0, "initial_std": 1.0, "crkr_bandwidth": 0.1, "crkr_ridge": 0.01,
        "crkr_cost_scale": 1.0, "fd_centers": 4, "fd_width": 0.7, "fd_perturbation": 0.05,
        "fd_learning_rate": 1e-3, "fd_contexts": 5}

register(
    Experiment(
        name="ch10-cannon",
        description="cannon: VIP I-projection vs M-projection vs CRKR (Fig. 10.3)",
        budgets={
            "smoke": {"trials": 1, "n_episodes": 40, "eval_every": 20, "n_test_contexts": 5,
                      "popsize": 10, "n_history": 40,
                      **_VIP, "n_iterations": 2, "n_gradient_steps": 3, "fd_episodes": 0},
            "default": {"trials": 4, "n_episodes": 600, "eval_every": 50,
                        "n_test_contexts": 20, "popsize": 10, "n_history": 300, **_VIP,
                        "fd_episodes": 20_000},
            "paper": {"trials": 20, "n_episodes": 2000, "eval_every": 50,
                      "n_test_contexts": 20, "popsize": 10, "n_history": 1000, **_VIP,
                      "fd_episodes": 100_000},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=cannon_figures,
        schema=SCHEMA,
        check_config=check_config,
        reference={"final_distance_iproj": 0.08, "final_distance_mproj": 0.26,
                   "final_distance_crkr": "> final_distance_mproj",
                   "final_distance_fd": "converges after about 1e5 episodes"},
        thesis_location="ch. 10.5 (Fig. 10.3)",
    )
)
