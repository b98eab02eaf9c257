r"""``ch4-acrobot``: acrobot swing-up (ch. 4.5.2, Fig. 4.2b), LAWER vs CE-Tree.

The task of ch. 4.5.2 (:class:`~ocskills.tasks.swingup.AcrobotSwingUp`: both masses 1 kg, both
links 0.5 m, elbow torque ``|u| <= 5 Nm``, dt = 0.1 s, 100 steps, reward
``r = -c1 |s - s_G|^2 - c2 |a|^2`` with ``c2`` from the budget), ``L = 100`` iterations,
``D = diag(20, 23.6, 10, 10.5)`` on the observation ``(q_1, q_2, qd_1, qd_2)`` (both angles
wrapped to ``(-pi, pi]``), ``D_A = diag(2)``, per cycle 25 episodes from the bottom and 25 from
random positions, ``gamma = 0.99``. After every cycle the exploration-free policy runs from the
bottom. Metrics per method ``<m>`` (:mod:`~ocskills.experiments.ch04_lawer.learners`), with
``mujoco_gap_<m>``: the final greedy policy's return on the model vs on the MuJoCo twin.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ocskills.experiments.ch04_lawer.experiment import comparison_experiment
from ocskills.experiments.ch04_lawer.figures import curves_and_actions
from ocskills.experiments.ch04_lawer.learners import run_methods
from ocskills.experiments.framework.registry import register
from ocskills.learn.value import WrappedAngles
from ocskills.tasks import make_task


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Every method for one seed, each checked on the MuJoCo twin."""
    task = make_task("acrobot-swingup", c2=float(config["c2"]))
    runs = run_methods(task, config, seed, WrappedAngles(2), mujoco=True)
    return {"metrics": {}, "runs": runs, "dt": task.dt}


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Learning curves with 95 % intervals (Fig. 4.2b) and the greedy elbow torques."""
    title = "ch4-acrobot: LAWER vs CE-Tree (mean and 95 % interval over trials)"
    path = out_dir / "ch4_acrobot.png"
    return [curves_and_actions(records, path, title, "elbow torque [Nm]", False)]


register(
    comparison_experiment(
        name="ch4-acrobot",
        description="acrobot swing-up: LAWER vs CE-Tree (Fig. 4.2b)",
        run_trial=run_trial,
        make_figures=make_figures,
        common={"c2": 0.01, "tau": 2.0, "D": [20.0, 23.6, 10.0, 10.5], "D_A": [2.0],
                "methods": ["lawer", "cetree"]},
        sizes={
            "default": {"trials": 3, "cycles": 6, "iterations": 40, "n_fixed": 5, "n_random": 5,
                        "n_steps": 100},
            "paper": {"trials": 10, "cycles": 30, "iterations": 100, "n_fixed": 25,
                      "n_random": 25, "n_steps": 100},
        },
        kernel_sizes=(4, 1),
        wall_times=(17600.0, 201900.0),
        thesis_location="ch. 4.5.2, Fig. 4.2b; wall times ch. 4.6 (3.2 GHz P4 Xeon)",
    )
)
