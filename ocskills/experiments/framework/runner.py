"""The experiment runner: budgets, seeds, executors, resumable trial files, results and figures.

:func:`run_experiment` is what ``ocskills reproduce`` calls. Its steps, in order:

1. validate everything the user chose (experiment, budget, overrides, trials, seed, executor,
   workers);
2. create ``OUT/NAME/trials``, prove it writable and lock ``OUT/NAME`` for the whole run (a
   second run into the same folder is refused at once, :mod:`.lock`); remove the temporary
   files and figure folders of killed runs - before any computation;
3. load the finished trials of the same configuration (refusing a different one);
4. run the other trials through the executor, writing each trial file as soon as it finishes;
5. aggregate, draw the figures (in a temporary folder, moved in place on success) and write
   ``results.json`` atomically.

A failure at any step leaves only complete trial files (and no new ``results.json``); a run
that stored no trial removes the folders it created.
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import ocskills
from ocskills.core.exceptions import OcskillsError, OutputError, SolverError
from ocskills.experiments.framework.budget import RunConfig
from ocskills.experiments.framework.executors import (
    Executor,
    TrialOutcome,
    TrialTask,
    make_executor,
    outcome_error,
)
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.progress import trial_progress
from ocskills.experiments.framework.registry import get_experiment
from ocskills.experiments.framework.results import (
    ResultsFolder,
    TrialEntry,
    check_metrics,
    figures_prefix,
    normalize_record,
)


@dataclass(frozen=True)
class RunResult:
    """What :func:`run_experiment` produced (also written to ``results_path``).

    Attributes
    ----------
    experiment : Experiment
        The experiment that ran.
    config : RunConfig
        Budget, overrides, seed and trial count.
    metrics : dict
        Aggregated metrics, name -> number (``None`` for NaN).
    reference : dict
        Thesis values, name -> value.
    records : list of dict
        Per-trial records in trial order (as stored in JSON).
    figures : list of Path
        The PNG files written.
    results_path : Path
        ``OUT/NAME/results.json``.
    wall_time_s : float
        Duration of this call [s].
    n_resumed : int
        Trials loaded from disk instead of computed.
    """

    experiment: Experiment
    config: RunConfig
    metrics: dict[str, float | None]
    reference: dict[str, float | str]
    records: list[dict[str, Any]]
    figures: list[Path]
    results_path: Path
    wall_time_s: float
    n_resumed: int


def _entry(name: str, outcome: TrialOutcome) -> TrialEntry:
    where = f"trial {outcome.index} (seed {outcome.seed}) of experiment {name!r}"
    record = normalize_record(outcome.record, where)
    return TrialEntry(outcome.index, outcome.seed, outcome.wall_time_s, record)


def _run_pending(
    exp: Experiment,
    config: RunConfig,
    runner: Executor,
    folder: ResultsFolder,
    finished: dict[int, TrialEntry],
    progress: bool | None,
) -> None:
    """Run the trials missing from ``finished``; store each one as it completes."""
    tasks = [TrialTask(i, s) for i, s in enumerate(config.trial_seeds) if i not in finished]
    failure: OcskillsError | None = None
    with trial_progress(exp.name, config.n_trials, len(finished), progress) as bar:
        outcomes = runner.run(exp.run_trial, config.trial_config, tasks)
        try:
            for outcome in outcomes:
                if outcome.failed:
                    failure = failure or outcome_error(exp.name, outcome)
                    continue
                try:
                    entry = _entry(exp.name, outcome)
                except SolverError as exc:
                    failure = failure or exc
                    continue
                folder.write_trial(config, entry)
                finished[entry.index] = entry
                bar.update(1)
        finally:
            close = getattr(outcomes, "close", None)
            if close is not None:
                close()
    if failure is not None:
        raise failure


def _make_figures(
    exp: Experiment, records: list[dict[str, Any]], metrics: dict[str, Any], folder: Path
) -> list[Path]:
    """Draw the figures into a temporary folder, then move the PNGs into ``folder``.

    An exception of ``make_figures`` propagates unchanged (a bug in a figure is not a solver
    failure), with a note naming the experiment.
    """
    moved: list[Path] = []
    with tempfile.TemporaryDirectory(prefix=figures_prefix(), dir=folder) as tmp:
        tmp_dir = Path(tmp)
        try:
            paths = list(exp.make_figures(records, metrics, tmp_dir))
        except Exception as exc:
            exc.add_note(f"while drawing the figures of experiment {exp.name!r}")
            raise
        for path in paths:
            src = Path(path)
            if src.resolve().parent != tmp_dir.resolve() or not src.is_file():
                raise OutputError(
                    f"experiment {exp.name!r}: make_figures must write files directly into the "
                    f"folder it is given and return their paths; got {str(path)!r}"
                )
        for path in paths:
            target = folder / Path(path).name
            os.replace(path, target)
            moved.append(target)
    return moved


def _aggregate(
    exp: Experiment, records: list[dict[str, Any]], config: RunConfig
) -> dict[str, float | None]:
    """``exp.aggregate`` checked; its own exceptions propagate unchanged with a note."""
    where = f"aggregate of experiment {exp.name!r}"
    try:
        metrics = exp.aggregate(records, config.trial_config)
    except Exception as exc:
        exc.add_note(f"in the {where}")
        raise
    return check_metrics(normalize_record({"metrics": metrics}, where)["metrics"], where)


def _run_locked(
    exp: Experiment,
    config: RunConfig,
    runner: Executor,
    folder: ResultsFolder,
    progress: bool | None,
    start: float,
) -> tuple[Path, list[dict[str, Any]], dict[str, float | None], list[Path], int, float]:
    """Steps 3-5 of the module docstring, inside the folder's lock."""
    finished = folder.load_finished(config)
    n_resumed = len(finished)
    _run_pending(exp, config, runner, folder, finished, progress)

    records = [finished[i].record for i in range(config.n_trials)]
    metrics = _aggregate(exp, records, config)
    figures = _make_figures(exp, records, metrics, folder.path)
    wall = time.perf_counter() - start
    results = {
        "experiment": exp.name,
        "description": exp.description,
        "budget": config.budget,
        "seed": config.seed,
        "n_trials": config.n_trials,
        "overrides": dict(config.overrides),
        "config": config.as_dict(),
        "config_hash": config.hash,
        "version": ocskills.__version__,
        "executor": runner.name,
        "workers": runner.workers,
        "wall_time_s": wall,
        "trial_time_s": sum(finished[i].wall_time_s for i in range(config.n_trials)),
        "n_resumed": n_resumed,
        "finished_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "metrics": metrics,
        "reference": dict(exp.reference),
        "thesis_location": exp.thesis_location,
        "figures": [p.name for p in figures],
        "trials": [finished[i].as_result() for i in range(config.n_trials)],
    }
    return folder.write_results(results), records, metrics, figures, n_resumed, wall


def run_experiment(
    experiment: str | Experiment,
    *,
    budget: str = "default",
    trials: int | None = None,
    seed: int = 0,
    executor: str | Executor = "process",
    workers: int | None = None,
    out_dir: str | os.PathLike[str] = "results",
    progress: bool | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> RunResult:
    """Run (or resume) an experiment and write ``OUT/NAME/results.json`` and its figures.

    Parameters
    ----------
    experiment : str or Experiment
        A registered name or an :class:`Experiment`.
    budget : {"smoke", "default", "paper"}
        Which sizes to use.
    trials : int, optional
        Number of trials (>= 1); default ``experiment.default_trials(budget)``.
    seed : int
        Root seed (>= 0); trial ``i`` gets ``spawn_seeds(seed, trials)[i]``, whatever the
        executor and worker count.
    executor : {"serial", "process", "ray"} or Executor
        Where trials run.
    workers : int, optional
        Parallel workers (default ``min(2, os.cpu_count())``; ignored by ``serial``).
    out_dir : path
        Output folder; results go to ``out_dir/NAME``.
    progress : bool, optional
        Show a progress bar on stderr; ``None``: only if stderr is a terminal.
    overrides : mapping, optional
        Budget entries to replace, key -> value (``ocskills reproduce --set KEY=VALUE``),
        e.g. ``{"push_sweep": [10, 15]}``. Each key must be one of the budget's keys and each
        value must keep the JSON type of the budget's value (an int may replace a float;
        anything may replace ``None``); see :mod:`ocskills.experiments.framework.overrides`.
        ``overrides["trials"]`` is the same as ``trials`` (both, disagreeing: an error). The
        overrides are part of the run configuration: a folder holding a run with other
        values is refused. They are recorded in ``results.json`` (``"overrides"``) and in
        every trial file.

    Returns
    -------
    RunResult

    Raises
    ------
    UnknownNameError
        Unknown experiment, budget, executor or override key.
    ConfigError
        Bad trial count, seed, workers or override value, or the folder holds another
        configuration.
    OutputError
        The output folder cannot be created or written (raised before any trial runs).
    FolderLockedError
        Another process is running into the same folder (names its PID).
    MissingDependencyError
        ``executor="ray"`` without ray installed.
    OcskillsError
        A trial failed: its own :class:`OcskillsError` (noted with trial index and seed) or a
        :class:`~ocskills.experiments.framework.executors.TrialError`. Finished trials stay on disk.
    Exception
        Whatever ``aggregate`` or ``make_figures`` raised, unchanged, with a note naming the
        experiment (a bug there is not disguised as a solver failure).
    """
    start = time.perf_counter()
    exp = experiment if isinstance(experiment, Experiment) else get_experiment(experiment)
    config = RunConfig.create(exp, budget, trials, seed, overrides)
    runner = make_executor(executor, workers)
    runner.check(exp.run_trial, config.trial_config)
    folder = ResultsFolder(out_dir, exp.name)
    folder.prepare()
    try:
        with folder.lock():
            folder.remove_stale()
            path, records, metrics, figures, n_resumed, wall = _run_locked(
                exp, config, runner, folder, progress, start
            )
    finally:
        folder.remove_if_empty()  # a run that stored nothing leaves no folders behind
    return RunResult(
        exp, config, metrics, dict(exp.reference), records, figures, path, wall, n_resumed
    )

