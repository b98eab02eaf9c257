"""Tiny experiments for the runner tests (imported by the tests and with `--plugin`).

toy-mean: each trial estimates the mean of N(1.5, 1) from `samples` seeded draws; the
aggregate is the mean of the trial estimates and its error, the reference is the true mean.
toy-sleep: toy-mean whose trials sleep and append their index to $OCSKILLS_TOY_LOG.
toy-fail: toy-mean whose trial `fail_at` raises.
toy-gate: toy-mean whose trials from `free_trials` on wait (up to 120 s) until the file
$OCSKILLS_TOY_GATE exists: a run that is still busy for as long as a test needs.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments import Experiment, register
from ocskills.experiments.framework.figures import new_figure, save_figure

TRUE_MEAN = 1.5


def mean_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    draws = rng.normal(TRUE_MEAN, 1.0, size=int(config["samples"]))
    return {"metrics": {"estimate": float(draws.mean())}, "first_draws": draws[:5]}


def sleep_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    log = os.environ.get("OCSKILLS_TOY_LOG")
    if log:
        with open(log, "a") as fh:
            fh.write(f"{trial_index}\n")
    time.sleep(float(config["sleep_s"]))
    return mean_trial(config, trial_index, seed)


def fail_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    if trial_index == config["fail_at"]:
        raise ZeroDivisionError("toy failure")
    return mean_trial(config, trial_index, seed)


def gate_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    gate = os.environ.get("OCSKILLS_TOY_GATE")
    if gate and trial_index >= config["free_trials"]:
        deadline = time.monotonic() + 120.0
        while not os.path.exists(gate) and time.monotonic() < deadline:
            time.sleep(0.02)
    return mean_trial(config, trial_index, seed)


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, float]:
    estimates = np.array([r["metrics"]["estimate"] for r in records])
    mean = float(estimates.mean())
    return {"mean": mean, "abs_error": abs(mean - TRUE_MEAN), "n": len(records)}


def figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    fig = new_figure(figsize=(4, 3))
    ax = fig.add_subplot()
    ax.plot([r["metrics"]["estimate"] for r in records], "o")
    ax.axhline(TRUE_MEAN)
    return [save_figure(fig, out_dir / "estimates.png")]


def _budgets(trials: tuple[int, int, int], **extra: Any) -> dict[str, dict[str, Any]]:
    return {
        b: {"trials": n, "samples": 200 * (k + 1), **extra}
        for k, (b, n) in enumerate(zip(("smoke", "default", "paper"), trials, strict=True))
    }


TOY_MEAN = register(
    Experiment(
        name="toy-mean",
        description="estimate the mean of N(1.5, 1) from seeded draws",
        budgets=_budgets((4, 6, 20)),
        run_trial=mean_trial,
        aggregate=aggregate,
        make_figures=figures,
        reference={"mean": TRUE_MEAN},
        thesis_location="(toy: the true mean)",
    ),
    replace=True,
)
TOY_SLEEP = register(
    Experiment(
        name="toy-sleep",
        description="toy-mean with sleeping, logging trials",
        budgets=_budgets((8, 8, 8), sleep_s=0.25),
        run_trial=sleep_trial,
        aggregate=aggregate,
        reference={"mean": TRUE_MEAN},
    ),
    replace=True,
)
TOY_FAIL = register(
    Experiment(
        name="toy-fail",
        description="toy-mean whose trial 2 raises",
        budgets=_budgets((5, 5, 5), fail_at=2),
        run_trial=fail_trial,
        aggregate=aggregate,
    ),
    replace=True,
)
TOY_GATE = register(
    Experiment(
        name="toy-gate",
        description="toy-mean whose later trials wait for a gate file",
        budgets=_budgets((4, 4, 4), free_trials=1),
        run_trial=gate_trial,
        aggregate=aggregate,
    ),
    replace=True,
)
