r"""``ch7-balance2``: 2-link balancing after a push with motion templates (Sec. 7.5.2).

Figs. 7.5b, 7.6. The 2-link balancer (1 m, 35 kg per link; ankle [-0.8, 0.4], hip [-0.1, 1.5]
rad, -10 000 on leaving them; |u| <= 70 / 500 Nm: the task ``balance2-push`` with the ch. 7.5
cost) is pushed by each force of ``forces`` (thesis: 10, 15, 20, 25 Ns). One learner per method
(``mt_tree``, the thesis'; ``mt_gauss`` if listed) sees all pushes: every cycle collects
``episodes`` (L) exploring episodes and one greedy episode per push, fits, and evaluates the
greedy policy on every push; the learning curve is the mean greedy return over the pushes.
Templates: :func:`~ocskills.movement.templates.balance_templates` (``m0`` directly, or ``m1``
with a set-point then ``m0``).

Metrics per method ``<m>`` as in ``ch7-swingup1`` (without ``episodes_to_flat_final_<m>``:
flat LAWER is not run here, as in the thesis), and for the first method and every push
``F``: ``uses_hip_strategy_F<F>`` (over the trials, the fraction of final greedy policies that
choose ``m1`` and bend the hip by more than :data:`HIP_BEND` rad; 0 or 1 for one trial) and
``fallen_rate_F<F>`` (the fraction whose final greedy episode falls).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.experiments.ch07_templates.figures import balance_figure, curves_figure
from ocskills.experiments.ch07_templates.learners import mt_run
from ocskills.experiments.ch07_templates.problems import balance2_problem
from ocskills.experiments.ch07_templates.swingup1 import SCHEMA as SWINGUP1_SCHEMA
from ocskills.experiments.ch07_templates.swingup1 import aggregate as curve_metrics
from ocskills.experiments.ch07_templates.swingup1 import (
    check_config as check_methods_and_schedule,
)
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Choice, ListOf, Number, Schema
from ocskills.tasks import make_task
from ocskills.tasks.balance2 import PUSH_POINTS

#: Methods of ``ch7-balance2``.
BALANCE_METHODS = ("mt_tree", "mt_gauss")
#: Hip bend [rad] above which a policy that chooses ``m1`` uses the ankle-hip strategy.
HIP_BEND = 0.3


def push_tasks(config: Mapping[str, Any]) -> list[Any]:
    """One ``balance2-push`` task (ch. 7.5 cost) per force of ``forces``, at ``push_point``."""
    return [make_task("balance2-push", cost="ch7.5.2", push=float(f), c2=float(config["c2"]),
                      duration=float(config["horizon"]),
                      push_frame=PUSH_POINTS[str(config["push_point"])])
            for f in config["forces"]]


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Every method for one seed, on all pushes."""
    tasks = push_tasks(config)
    problem = balance2_problem(config)
    runs = {m: mt_run(tasks, config, "tree" if m == "mt_tree" else "gauss", seed,
                      mujoco=bool(config["mujoco"]), problem=problem)
            for m in config["methods"]}
    return {"metrics": {}, "runs": runs, "dt": tasks[0].dt,
            "forces": [float(f) for f in config["forces"]]}


def strategy(episode: Mapping[str, Any]) -> tuple[bool, bool]:
    """``(uses the hip strategy, fell)`` of a final greedy episode summary.

    The hip strategy: the first template is ``m1`` and the hip angle (state entry 1) exceeds
    :data:`HIP_BEND`; fallen: the task's state became terminal (a joint left its range).
    """
    states = np.asarray(episode["states"], dtype=np.float64)
    hip = bool(episode["templates"][0]["template"] == "m1" and np.max(states[:, 1]) > HIP_BEND)
    return hip, bool(episode["terminal"])


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]
              ) -> dict[str, float]:
    """Curve metrics of ``ch7-swingup1`` plus the strategy and fall rates per push."""
    metrics = curve_metrics(records, config)
    method = next(iter(records[0]["runs"]))
    for k, force in enumerate(config["forces"]):
        flags = np.array([strategy(r["runs"][method]["final"][k]) for r in records])
        metrics[f"uses_hip_strategy_F{float(force):g}"] = float(flags[:, 0].mean())
        metrics[f"fallen_rate_F{float(force):g}"] = float(flags[:, 1].mean())
    return metrics


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Figs. 7.5b (learning curve) and 7.6 (torques and hip angle per push)."""
    method = next(iter(records[0]["runs"]))
    forces = [float(f) for f in records[0]["forces"]]
    return [
        curves_figure(records, out_dir / "ch7_balance2_curves.png",
                      "ch7-balance2: greedy return (mean over pushes), trials' range (Fig. 7.5b)"),
        balance_figure(records, method, forces, out_dir / "ch7_balance2_strategies.png"),
    ]


def check_config(config: Mapping[str, Any]) -> None:
    """``ch7-swingup1``'s checks (methods, ``M_opt``) and forces without repeats."""
    check_methods_and_schedule(config)
    forces = list(config["forces"])
    if len(set(forces)) != len(forces):
        raise ConfigError(f"forces must not repeat, got {forces}")


_POSITIVE = Number(positive=True, maximum=1e4)
_SHARED = ("cycles", "episodes", "iterations", "beta", "lam", "eta_exp", "n_opt", "m_opt",
           "n_trees", "k_split", "n_min", "param_scale", "temperature", "value_targets",
           "advantage_q", "unsupported", "step_rule", "activation_start", "mujoco",
           "final_template", "balance_hold", "tree_backend")
SCHEMA: Schema = {
    **{k: SWINGUP1_SCHEMA[k] for k in _SHARED},
    "methods": ListOf(Choice(BALANCE_METHODS), min_len=1, max_len=len(BALANCE_METHODS)),
    "forces": ListOf(Number(minimum=0.0, maximum=100.0), min_len=1, max_len=10),  # F [N s]
    "c2": Number(minimum=0.0, maximum=1e3),  # torque weight of the ch. 7.5 cost
    "horizon": Number(positive=True, maximum=60.0),  # episode length [s] (m0 holds until then)
    "push_point": Choice(tuple(PUSH_POINTS)),  # where the impulse acts (the thesis: not said)
    "D": ListOf(_POSITIVE, min_len=4, max_len=4),  # Gaussian state kernel (MT-Gauss, support)
}

_COMMON: dict[str, Any] = {
    "methods": ["mt_tree"], "forces": [10.0, 15.0, 20.0, 25.0], "c2": 1e-4, "horizon": 5.0,
    "final_template": "cut", "balance_hold": 5.0, "push_point": "shoulder",
    "beta": 0.2, "lam": 0.025, "eta_exp": 25.0, "n_trees": 80, "k_split": 20, "n_min": 8,
    "tree_backend": "compiled",
    "D": [10.0, 2.0, 1.0, 0.2], "param_scale": 10.0, "temperature": 1.0,
    "value_targets": "fitted", "advantage_q": "fitted", "unsupported": "extrapolate",
    "step_rule": "projected", "activation_start": "uniform", "mujoco": True,
}
register(
    Experiment(
        name="ch7-balance2",
        description="2-link balancing after pushes of 10-25 Ns with motion templates: ankle "
                    "vs ankle-hip strategy (Figs. 7.5b, 7.6)",
        budgets={
            "smoke": {"trials": 1, **_COMMON, "methods": list(BALANCE_METHODS), "cycles": 2,
                      "episodes": 1, "horizon": 1.0, "iterations": 2, "n_opt": 20, "m_opt": 10,
                      "n_trees": 5},
            "default": {"trials": 2, **_COMMON, "cycles": 8, "episodes": 10,
                        "iterations": 10, "n_opt": 200, "m_opt": 100},
            "paper": {"trials": 10, **_COMMON, "cycles": 20, "episodes": 20,
                      "iterations": 30, "n_opt": 1000, "m_opt": 100},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        reference={"uses_hip_strategy_F10": 0.0, "uses_hip_strategy_F15": 0.0,
                   "uses_hip_strategy_F20": 1.0, "uses_hip_strategy_F25": 1.0},
        thesis_location="ch. 7.5.2, Figs. 7.5b, 7.6",
        check_config=check_config,
        schema=SCHEMA,
    )
)
