r"""``ch4-puddle2d`` and ``ch4-puddle3d``: dynamic puddle worlds (ch. 4.5.3, Figs. 4.2c, 4.3).

The tasks of ch. 4.5.3 (:class:`~ocskills.tasks.puddle_dynamic.DynamicPuddleWorld`: a ``k``-D
point mass of 1 kg, ``|F_i| <= 2 N``, positions in ``[0, 1]``, velocities in ``[-1, 1]``,
dt = 0.1 s, 50 steps, velocities zeroed and reward -5 at the border, reward
``r = -c1 |s - s_G|^2 - c2 |a|^2`` plus the puddles, ``c2`` from the budget), ``L = 50``
iterations, per cycle 20 episodes from the fixed start and 20 from random positions,
``gamma = 0.99``; ``k = 2``: ``D = diag(10, 10, 2.5, 2.5)``, ``D_A = diag(2.5, 2.5)``;
``k = 3``: ``D = diag(8, 8, 8, 2, 2, 2)``, ``D_A = diag(1, 1, 1)``, on the state
``(p, v)``. After every cycle the exploration-free policy runs from the fixed start. Metrics per
method ``<m>`` (:mod:`~ocskills.experiments.ch04_lawer.learners`). The task is a point mass
written in CasADi: it has no MuJoCo twin.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from ocskills.experiments.ch04_lawer.experiment import comparison_experiment
from ocskills.experiments.ch04_lawer.figures import curves_and_actions
from ocskills.experiments.ch04_lawer.learners import run_methods
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.schema import Count
from ocskills.learn.value import identity
from ocskills.tasks import make_task


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Every method for one seed on the ``config["dim"]``-D puddle world."""
    name: Literal["puddle-dynamic-2d", "puddle-dynamic-3d"]
    name = "puddle-dynamic-2d" if int(config["dim"]) == 2 else "puddle-dynamic-3d"
    task = make_task(name, c2=float(config["c2"]))
    runs = run_methods(task, config, seed, identity)
    return {"metrics": {}, "runs": runs, "dt": task.dt, "dim": task.dim}


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Learning curves with 95 % intervals (Fig. 4.3a/b), greedy forces per method (4.3c/d)."""
    dim = int(records[0]["dim"])
    title = f"ch4-puddle{dim}d: LAWER vs CE-Tree (mean and 95 % interval over trials)"
    path = out_dir / f"ch4_puddle{dim}d.png"
    return [curves_and_actions(records, path, title, "force [N]", True)]


def puddle_experiment(dim: int, d: list[float], d_a: list[float]) -> Experiment:
    """The ``ch4-puddle<dim>d`` experiment with the thesis' kernels ``d``, ``d_a``."""
    return comparison_experiment(
        name=f"ch4-puddle{dim}d",
        description=f"{dim}-D dynamic puddle world: LAWER vs CE-Tree, force trajectories "
        f"(Fig. 4.3{'a' if dim == 2 else 'b-d'})",
        run_trial=run_trial,
        make_figures=make_figures,
        common={"dim": dim, "c2": 0.01, "tau": 2.0, "D": d, "D_A": d_a,
                "methods": ["lawer", "cetree"]},
        sizes={
            "default": {"trials": 3, "cycles": 8, "iterations": 50, "n_fixed": 5, "n_random": 5,
                        "n_steps": 50},
            "paper": {"trials": 10, "cycles": 30, "iterations": 50, "n_fixed": 20,
                      "n_random": 20, "n_steps": 50},
        },
        kernel_sizes=(2 * dim, dim),
        wall_times={2: (13700.0, 134400.0), 3: (24200.0, 212000.0)}[dim],
        thesis_location="ch. 4.5.3, Figs. 4.2c, 4.3; wall times ch. 4.6 (3.2 GHz P4 Xeon)",
        extra_schema={"dim": Count(dim, dim)},  # fixed by the name
    )


register(puddle_experiment(2, [10.0, 10.0, 2.5, 2.5], [2.5, 2.5]))
register(puddle_experiment(3, [8.0, 8.0, 8.0, 2.0, 2.0, 2.0], [1.0, 1.0, 1.0]))
