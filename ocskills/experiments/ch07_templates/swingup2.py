r"""``ch7-swingup2``: 2-link pendulum swing-up with motion templates vs flat LAWER (Sec. 7.5.1.2).

Figs. 7.4, 7.5a. One trial runs every method of ``methods`` (MT-Tree and flat LAWER in the
thesis; MT-Gauss as well if listed) on the 2-link pendulum (1 m, 1 kg at each link's center)
with the 2-link template set
(:func:`~ocskills.experiments.ch07_templates.problems.swingup2_problem`: peaks with a height and
an offset per joint, 5 and 3 parameters; m5 with two 2 x 2 gain matrices). Flat LAWER uses
``D = diag(6.36, 2.38, 3.18, 1.06)`` and ``tau = 4``.

Metrics per method ``<m>`` as in ``ch7-swingup1``: ``final_return_<m>_mean`` / ``_std``,
``best_return_<m>``, ``early_return_<m>_mean``, ``episodes_to_flat_final_<m>`` and
``mujoco_final_return_<m>_mean``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ocskills.experiments.ch07_templates.figures import curves_figure, torque_figure
from ocskills.experiments.ch07_templates.learners import METHODS, method_run
from ocskills.experiments.ch07_templates.problems import swingup2_problem
from ocskills.experiments.ch07_templates.swingup1 import (
    SCHEMA as SWINGUP1_SCHEMA,
)
from ocskills.experiments.ch07_templates.swingup1 import (
    aggregate,
    check_config,
)
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Count, ListOf, Number, Schema
from ocskills.tasks import make_task


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Every method for one seed."""
    task = make_task("double-pendulum-swingup", c2=float(config["c2"]),
                     substeps=int(config["substeps"]))
    problem = swingup2_problem(config)
    mujoco = bool(config["mujoco"])
    runs = {m: method_run(m, task, config, seed, mujoco, problem) for m in config["methods"]}
    return {"metrics": {}, "runs": runs, "dt": task.dt}


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Figs. 7.4a (torques of both joints and templates) and 7.5a (learning curves)."""
    return [
        torque_figure(records, out_dir / "ch7_swingup2_torques.png",
                      "ch7-swingup2: final greedy torques u1, u2, templates shaded (Fig. 7.4)"),
        curves_figure(records, out_dir / "ch7_swingup2_curves.png",
                      "ch7-swingup2: greedy return, mean and range over trials (Fig. 7.5a)"),
    ]


_POSITIVE = Number(positive=True, maximum=1e4)
SCHEMA: Schema = {
    **{k: v for k, v in SWINGUP1_SCHEMA.items()
       if k not in ("sweep_c2", "lambda_sweep", "n_min_sweep")},
    "D": ListOf(_POSITIVE, min_len=4, max_len=4),  # Gaussian state kernel (flat LAWER, MT-Gauss)
    "D_ext": ListOf(_POSITIVE, min_len=6, max_len=6),  # ... of m2, m4 ([s, u_t])
    "D_A": ListOf(_POSITIVE, min_len=2, max_len=2),  # flat LAWER's action kernel
    "substeps": Count(1, 100),  # RK4 steps per 50 ms control step (link 2 spins fast)
}

_COMMON: dict[str, Any] = {
    "c2": 0.025, "methods": ["mt_tree", "flat"], "horizon": 10.0, "beta": 0.2,
    "final_template": "full", "balance_hold": 20.0,
    "lam": 0.025, "eta_exp": 25.0, "n_trees": 80, "k_split": 20, "n_min": 8,
    "tree_backend": "compiled",
    "D": [6.36, 2.38, 3.18, 1.06], "D_ext": [6.36, 2.38, 3.18, 1.06, 0.25, 0.25],
    "param_scale": 10.0, "temperature": 1.0, "tau": 4.0, "D_A": [0.5, 0.5],
    "value_targets": "fitted", "advantage_q": "fitted", "unsupported": "extrapolate",
    "step_rule": "projected", "activation_start": "uniform", "balance_after": "any",
    "start_reading": "start", "mujoco": True, "substeps": 8,
}
register(
    Experiment(
        name="ch7-swingup2",
        description="2-link pendulum swing-up: motion templates (tree kernels) vs flat LAWER "
                    "(Figs. 7.4, 7.5a)",
        budgets={
            "smoke": {"trials": 1, **_COMMON, "methods": list(METHODS), "cycles": 2,
                      "episodes": 2, "horizon": 2.0, "balance_hold": 2.0, "iterations": 2,
                      "flat_iterations": 2,
                      "n_opt": 20, "m_opt": 10, "n_trees": 5},
            "default": {"trials": 2, **_COMMON, "cycles": 10, "episodes": 20,
                        "iterations": 10, "flat_iterations": 20, "n_opt": 200, "m_opt": 100},
            "paper": {"trials": 10, **_COMMON, "cycles": 40, "episodes": 50,
                      "iterations": 30, "flat_iterations": 50, "n_opt": 1000, "m_opt": 100},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        reference={"best_return_mt_tree": -15.6, "best_return_flat": -28.7},
        thesis_location="ch. 7.5.1.2, Figs. 7.4, 7.5a",
        check_config=check_config,
        schema=SCHEMA,
    )
)
