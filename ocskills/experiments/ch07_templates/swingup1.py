r"""``ch7-swingup1``: pendulum swing-up with motion templates vs flat LAWER (Sec. 7.5.1.1).

Figs. 7.1-7.3. One trial runs every method of ``methods``
(:mod:`~ocskills.experiments.ch07_templates.learners`: MT-Tree, MT-Gauss, flat LAWER) on the
pendulum swing-up with the torque weight ``c2`` and, when the budget lists them, the sweeps of
Fig. 7.3 (MT-Tree and MT-Gauss for each ``lambda`` of ``lambda_sweep``, MT-Tree for each
``n_min`` of ``n_min_sweep``, at ``c2 = sweep_c2``).

Metrics per method ``<m>``: ``final_return_<m>_mean`` / ``_std`` (greedy return after the last
cycle over the trials), ``best_return_<m>`` (maximum over the learning curve of the mean over
trials), ``early_return_<m>_mean`` (mean over the first fifth of the cycles),
``episodes_to_flat_final_<m>`` (episodes until the mean curve first reaches flat LAWER's final
mean return; ``None`` if never) and ``mujoco_final_return_<m>_mean`` (the final greedy policy
run on the MuJoCo twin).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.experiments.ch03_graphs.curves import first_reaching
from ocskills.experiments.ch07_templates.figures import curves_figure, sweep_figure, torque_figure
from ocskills.experiments.ch07_templates.learners import (
    FINAL_TEMPLATE,
    METHODS,
    method_run,
    mt_run,
)
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Choice, Count, Flag, ListOf, Number, Schema
from ocskills.learn.regression.tree_kernel import TREE_BACKENDS
from ocskills.learn.value.activations import ACTIVATION_STARTS, STEP_RULES
from ocskills.learn.value.awr import VALUE_TARGETS
from ocskills.learn.value.template_lawer import ADVANTAGE_Q, UNSUPPORTED_VALUES
from ocskills.movement.templates import BALANCE_AFTER, START_READINGS
from ocskills.tasks import make_task


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Every method (and the sweeps) for one seed."""
    task = make_task("pendulum-swingup", c2=float(config["c2"]))
    mujoco = bool(config["mujoco"])
    runs = {m: method_run(m, task, config, seed, mujoco) for m in config["methods"]}
    sweeps: dict[str, dict[str, Any]] = {"lambda": {}, "n_min": {}}
    if config["lambda_sweep"] or config["n_min_sweep"]:
        sweep_task = make_task("pendulum-swingup", c2=float(config["sweep_c2"]))
        for lam in config["lambda_sweep"]:
            for kernel in ("tree", "gauss"):
                sweeps["lambda"][f"{kernel} {float(lam):g}"] = mt_run(
                    sweep_task, config, kernel, seed, lam=float(lam))
        for n_min in config["n_min_sweep"]:
            sweeps["n_min"][str(int(n_min))] = mt_run(sweep_task, config, "tree", seed,
                                                      n_min=int(n_min))
    return {"metrics": {}, "runs": runs, "sweeps": sweeps, "dt": task.dt}


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """The metrics of the module docstring."""
    metrics: dict[str, Any] = {}  # episodes_to_flat_final_<m> may be None
    mean_curves = {}
    for m in records[0]["runs"]:
        curves = np.array([r["runs"][m]["returns"] for r in records], dtype=np.float64)
        mean_curves[m] = curves.mean(axis=0)
        n_early = max(1, curves.shape[1] // 5)
        metrics[f"final_return_{m}_mean"] = float(curves[:, -1].mean())
        metrics[f"final_return_{m}_std"] = float(curves[:, -1].std())
        metrics[f"best_return_{m}"] = float(mean_curves[m].max())
        metrics[f"early_return_{m}_mean"] = float(curves[:, :n_early].mean())
        if all("mujoco_return" in r["runs"][m] for r in records):
            metrics[f"mujoco_final_return_{m}_mean"] = float(
                np.mean([r["runs"][m]["mujoco_return"] for r in records]))
    if "flat" in mean_curves:
        flat_final = float(mean_curves["flat"][-1])
        for m, curve in mean_curves.items():
            episodes = records[0]["runs"][m]["episodes"]
            metrics[f"episodes_to_flat_final_{m}"] = first_reaching(
                episodes, curve.tolist(), flat_final)
    return metrics


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Figs. 7.1 (torques and templates), 7.2 (learning curves) and 7.3 (sweeps, if run)."""
    paths = [
        torque_figure(records, out_dir / "ch7_swingup1_torques.png",
                      "ch7-swingup1: final greedy torques, templates shaded (Fig. 7.1)"),
        curves_figure(records, out_dir / "ch7_swingup1_curves.png",
                      "ch7-swingup1: greedy return, mean and range over trials (Fig. 7.2)"),
    ]
    sweep = sweep_figure(records, out_dir / "ch7_swingup1_sweeps.png")
    return paths + ([sweep] if sweep is not None else [])


def check_config(config: Mapping[str, Any]) -> None:
    """Methods without repeats; ``episodes_to_flat_final`` needs ``flat`` among them."""
    methods = list(config["methods"])
    if len(set(methods)) != len(methods):
        raise ConfigError(f"methods must not repeat, got {methods}")
    if int(config["m_opt"]) > max(int(config["n_opt"]), 1):
        raise ConfigError(
            f"M_opt ({config['m_opt']}) must not exceed N_opt ({config['n_opt']})")


_POSITIVE = Number(positive=True, maximum=1e4)
SCHEMA: Schema = {
    "c2": Number(minimum=0.0, maximum=1e3),  # torque weight of the reward
    "sweep_c2": Number(minimum=0.0, maximum=1e3),  # c2 of the Fig. 7.3 sweeps
    "methods": ListOf(Choice(METHODS), min_len=1, max_len=len(METHODS)),
    "cycles": Count(1, 10_000),  # data collections
    "episodes": Count(1, 10_000),  # L exploring episodes per collection (+ 1 greedy)
    "horizon": Number(positive=True, maximum=1e3),  # episode length [s] (the returns' window)
    "final_template": Choice(FINAL_TEMPLATE),  # m5 runs its whole hold ("full") or is cut
    "balance_hold": Number(positive=True, maximum=1e3),  # m5's duration [s]
    "iterations": Count(1, 10_000),  # FQI iterations of MT learning
    "flat_iterations": Count(1, 10_000),  # FQI iterations of flat LAWER
    "beta": Number(minimum=0.0, maximum=1e2),  # discount rate [1/s]
    "lam": Number(minimum=0.0, maximum=1e4),  # lambda of eq. (7.8)
    "eta_exp": _POSITIVE,
    "n_opt": Count(0, 100_000),
    "m_opt": Count(1, 100_000),
    "n_trees": Count(1, 10_000),  # M
    "k_split": Count(1, 1000),  # K
    "n_min": Count(2, 10_000),
    "tree_backend": Choice(TREE_BACKENDS),  # compiled extra-trees or scikit-learn's
    "D": ListOf(_POSITIVE, min_len=2, max_len=2),  # Gaussian state kernel
    "D_ext": ListOf(_POSITIVE, min_len=3, max_len=3),  # ... of m2, m4 ([s, u_t])
    "param_scale": _POSITIVE,  # D_W = param_scale / width^2
    "temperature": _POSITIVE,  # soft-max template selection
    "tau": _POSITIVE,  # flat LAWER
    "D_A": ListOf(_POSITIVE, min_len=1, max_len=1),  # flat LAWER's action kernel
    "value_targets": Choice(VALUE_TARGETS),
    "advantage_q": Choice(ADVANTAGE_Q),  # Q(s_j, a_j) of eq. (7.8): fitted or the targets
    "unsupported": Choice(UNSUPPORTED_VALUES),  # V^p where the template has no data nearby
    "step_rule": Choice(STEP_RULES),
    "activation_start": Choice(ACTIVATION_STARTS),
    "balance_after": Choice(BALANCE_AFTER),
    "start_reading": Choice(START_READINGS),
    "mujoco": Flag(),
    "lambda_sweep": ListOf(Number(minimum=0.0, maximum=1e4), max_len=20),
    "n_min_sweep": ListOf(Count(2, 10_000), max_len=20),
}

_COMMON: dict[str, Any] = {
    "c2": 0.075, "sweep_c2": 0.025, "methods": list(METHODS), "horizon": 10.0, "beta": 0.2,
    "final_template": "full", "balance_hold": 20.0,
    "lam": 0.025, "eta_exp": 20.0, "n_trees": 80, "k_split": 20, "n_min": 7,
    "tree_backend": "compiled",
    "D": [30.0, 3.0], "D_ext": [30.0, 3.0, 1.0], "param_scale": 10.0, "temperature": 1.0,
    "tau": 4.0, "D_A": [2.0], "value_targets": "fitted", "advantage_q": "fitted",
    "unsupported": "extrapolate", "step_rule": "projected",
    "activation_start": "uniform", "balance_after": "any", "start_reading": "start",
    "mujoco": True,
}
register(
    Experiment(
        name="ch7-swingup1",
        description="pendulum swing-up: motion templates (tree / Gaussian kernels) vs flat "
                    "LAWER (Figs. 7.1-7.3)",
        budgets={
            "smoke": {"trials": 1, **_COMMON, "cycles": 2, "episodes": 2, "horizon": 2.0,
                      "balance_hold": 2.0,
                      "iterations": 2, "flat_iterations": 2, "n_opt": 20, "m_opt": 10,
                      "n_trees": 5, "lambda_sweep": [], "n_min_sweep": []},
            "default": {"trials": 2, **_COMMON, "cycles": 10, "episodes": 20,
                        "iterations": 10, "flat_iterations": 20, "n_opt": 200, "m_opt": 100,
                        "lambda_sweep": [], "n_min_sweep": []},
            "paper": {"trials": 10, **_COMMON, "cycles": 40, "episodes": 50,
                      "iterations": 30, "flat_iterations": 50, "n_opt": 1000, "m_opt": 100,
                      "lambda_sweep": [0.005, 0.025, 0.1, 0.5], "n_min_sweep": [3, 5, 7, 10, 15]},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        reference={"best_return_mt_tree": -38.5, "best_return_flat": -48.6},
        thesis_location="ch. 7.5.1.1, Figs. 7.1-7.3 (c2 = 0.075)",
        check_config=check_config,
        schema=SCHEMA,
    )
)
