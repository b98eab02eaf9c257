"""Reproductions of the thesis' experiments: registry, runner, executors and results files.

Register an :class:`Experiment` with :func:`register`; run it with :func:`run_experiment` or
``ocskills reproduce NAME``. See :mod:`ocskills.experiments.framework.experiment` for the contract
of
``run_trial``, ``aggregate`` and ``make_figures``.
"""

from ocskills.experiments.framework.budget import RunConfig
from ocskills.experiments.framework.executors import (
    EXECUTOR_NAMES,
    Executor,
    ProcessExecutor,
    RayExecutor,
    SerialExecutor,
    TrialError,
    make_executor,
)
from ocskills.experiments.framework.experiment import BUDGET_NAMES, Experiment, TrialRecord
from ocskills.experiments.framework.registry import (
    all_experiments,
    experiment_names,
    get_experiment,
    load_plugin,
    register,
    unregister,
)
from ocskills.experiments.framework.results import read_results
from ocskills.experiments.framework.runner import RunResult, run_experiment
from ocskills.experiments.framework.summary import format_summary

__all__ = [
    "BUDGET_NAMES",
    "EXECUTOR_NAMES",
    "Executor",
    "Experiment",
    "ProcessExecutor",
    "RayExecutor",
    "RunConfig",
    "RunResult",
    "SerialExecutor",
    "TrialError",
    "TrialRecord",
    "all_experiments",
    "experiment_names",
    "format_summary",
    "get_experiment",
    "load_plugin",
    "make_executor",
    "read_results",
    "register",
    "run_experiment",
    "unregister",
]
