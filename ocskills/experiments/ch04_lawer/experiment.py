"""The :class:`~ocskills.experiments.framework.experiment.Experiment` of a ch. 4 comparison.

:func:`comparison_experiment` builds the experiments that compare FQI methods on one task with
the statistics of :func:`~ocskills.experiments.ch04_lawer.learners.all_method_metrics`
(``ch4-acrobot``, ``ch4-puddle2d``, ``ch4-puddle3d``): their budgets share the learner keys of
:func:`~ocskills.experiments.ch04_lawer.learners.learner_schema` and the control-cost weight
``c2``, and the thesis' wall times per trial (ch. 4.6) are their references.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ocskills.experiments.ch04_lawer.learners import (
    all_method_metrics,
    check_config,
    learner_schema,
)
from ocskills.experiments.framework.experiment import Experiment, FigureFunction, TrialFunction
from ocskills.experiments.framework.schema import Number, Schema

#: Sizes of every comparison's ``smoke`` budget: seconds per run.
SMOKE = {"trials": 1, "cycles": 2, "iterations": 3, "n_fixed": 1, "n_random": 1, "n_steps": 20}


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    """Per-method statistics over the trials."""
    return all_method_metrics(records)


def comparison_experiment(
    name: str,
    description: str,
    run_trial: TrialFunction,
    make_figures: FigureFunction,
    common: Mapping[str, Any],
    sizes: Mapping[str, Mapping[str, Any]],
    kernel_sizes: tuple[int, int],
    wall_times: tuple[float, float],
    thesis_location: str,
    extra_schema: Schema | None = None,
) -> Experiment:
    """A ch. 4 comparison experiment.

    Parameters
    ----------
    name, description, run_trial, make_figures, thesis_location
        As in :class:`~ocskills.experiments.framework.experiment.Experiment`.
    common : mapping
        Budget keys shared by all budgets (task options, kernels, methods).
    sizes : mapping
        ``{"default": ..., "paper": ...}`` sizes (trials, cycles, iterations, episodes); the
        ``smoke`` sizes are :data:`SMOKE`.
    kernel_sizes : (int, int)
        Number of state and action variables (lengths of ``D`` and ``D_A``).
    wall_times : (float, float)
        The thesis' wall time per trial of LAWER and CE-Tree [s] (references).
    extra_schema : mapping, optional
        Schema of the budget keys beyond the learner keys and ``c2``.
    """
    schema: Schema = {
        **learner_schema(*kernel_sizes),
        "c2": Number(minimum=0.0, maximum=1e3),  # control-cost weight of the reward
        **(extra_schema or {}),
    }
    budgets = {"smoke": {**SMOKE, **common}}
    budgets.update({b: {**sizes[b], **common} for b in ("default", "paper")})
    return Experiment(
        name=name,
        description=description,
        budgets=budgets,
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        reference={"wall_time_lawer_s": wall_times[0], "wall_time_cetree_s": wall_times[1]},
        thesis_location=thesis_location,
        check_config=check_config,
        schema=schema,
    )
