"""The runner: results files, figures, seeds across executors, failures, config checks."""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ocskills
from ocskills.core.exceptions import BoundsError, ConfigError, OutputError, SolverError
from ocskills.core.seeding import spawn_seeds
from ocskills.experiments import (
    Experiment,
    TrialError,
    format_summary,
    load_plugin,
    read_results,
    run_experiment,
)

toy = load_plugin(Path(__file__).with_name("toy_experiments.py"))

RESULT_FIELDS = {
    "experiment", "budget", "seed", "version", "wall_time_s", "metrics", "reference", "trials",
    "figures", "config_hash", "n_trials",
}


def _numbers(results: Mapping[str, Any]) -> tuple[Any, Any]:
    """Metrics and trial records without timings: what must not depend on scheduling."""
    trials = [{k: v for k, v in t.items() if k != "wall_time_s"} for t in results["trials"]]
    return results["metrics"], trials


def test_results_file_fields_figures_and_values(tmp_path: Path) -> None:
    res = run_experiment("toy-mean", budget="smoke", seed=3, executor="serial", out_dir=tmp_path,
                         progress=True)
    data = json.loads(res.results_path.read_text())
    assert res.results_path == tmp_path / "toy-mean" / "results.json"
    assert RESULT_FIELDS <= set(data)
    assert data["version"] == ocskills.__version__
    assert (data["experiment"], data["budget"], data["seed"]) == ("toy-mean", "smoke", 3)
    assert data["reference"] == {"mean": 1.5}
    assert data["figures"] == ["estimates.png"]
    png = (tmp_path / "toy-mean" / "estimates.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # recompute the estimate independently from the documented seeding (exact up to 1e-12)
    seeds = spawn_seeds(3, 4)
    expected = np.mean([np.random.default_rng(s).normal(1.5, 1.0, 200).mean() for s in seeds])
    assert data["metrics"]["mean"] == pytest.approx(expected, abs=1e-12)
    assert data["metrics"]["abs_error"] == pytest.approx(abs(expected - 1.5), abs=1e-12)
    assert [t["trial_index"] for t in data["trials"]] == [0, 1, 2, 3]
    assert [t["seed"] for t in data["trials"]] == seeds
    assert len(data["trials"][0]["first_draws"]) == 5
    trial_files = sorted(p.name for p in (tmp_path / "toy-mean" / "trials").iterdir())
    assert trial_files == [f"trial_{i:04d}.json" for i in range(4)]
    assert read_results(tmp_path / "toy-mean") == data
    table = format_summary(res.metrics, res.reference)
    assert "thesis reference" in table and "1.5" in table


def test_serial_equals_process(tmp_path: Path) -> None:
    serial = run_experiment("toy-mean", budget="smoke", trials=5, seed=11, executor="serial",
                            out_dir=tmp_path / "s")
    process = run_experiment("toy-mean", budget="smoke", trials=5, seed=11, executor="process",
                             workers=2, out_dir=tmp_path / "p")
    # exact equality: a trial's numbers depend only on its seed
    assert _numbers(read_results(serial.results_path)) == _numbers(
        read_results(process.results_path))


@pytest.mark.ray
def test_serial_equals_ray(tmp_path: Path) -> None:
    if importlib.util.find_spec("ray") is None:
        pytest.skip("ray is not installed (pip install 'ocskills[ray]')")
    serial = run_experiment("toy-mean", budget="smoke", trials=5, seed=11, executor="serial",
                            out_dir=tmp_path / "s")
    on_ray = run_experiment("toy-mean", budget="smoke", trials=5, seed=11, executor="ray",
                            workers=2, out_dir=tmp_path / "r")
    assert _numbers(read_results(serial.results_path)) == _numbers(
        read_results(on_ray.results_path))
    import ray

    assert not ray.is_initialized()  # the executor shut down the instance it started


@pytest.mark.parametrize("executor", ["serial", "process"])
def test_failing_trial_keeps_finished_trials_and_writes_no_results(
    tmp_path: Path, executor: str
) -> None:
    with pytest.raises(TrialError, match=r"trial 2 \(seed 3241444873\) of experiment") as info:
        run_experiment("toy-fail", budget="smoke", executor=executor, out_dir=tmp_path)
    err = info.value
    assert (err.trial_index, err.trial_seed) == (2, spawn_seeds(0, 5)[2])
    assert "trial 2" in str(err) and "ZeroDivisionError" in str(err)
    assert isinstance(err, SolverError)
    folder = tmp_path / "toy-fail"
    assert not (folder / "results.json").exists()
    names = {p.name for p in (folder / "trials").iterdir()}
    assert "trial_0002.json" not in names
    assert {"trial_0000.json", "trial_0001.json"} <= names
    assert not [p for p in folder.rglob("*") if p.name.startswith(".")]  # no temporary files
    for path in (folder / "trials").iterdir():
        json.loads(path.read_text())  # every trial file is complete


def _raises_bounds(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    raise BoundsError("torque above its limit")


def _no_metrics(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    return {"values": [1, 2]}


def _inline(run_trial: Any) -> Experiment:
    return Experiment(
        name="inline", description="inline test experiment",
        budgets={b: {"trials": 2} for b in ("smoke", "default", "paper")},
        run_trial=run_trial, aggregate=toy.aggregate,
    )


def test_ocskills_error_from_trial_is_kept_with_a_note(tmp_path: Path) -> None:
    with pytest.raises(BoundsError, match=r"torque above its limit") as info:
        run_experiment(_inline(_raises_bounds), budget="smoke", executor="serial",
                       out_dir=tmp_path)
    assert info.value.trial_index == 0  # type: ignore[attr-defined]
    assert any("trial 0" in note for note in info.value.__notes__)


def test_record_without_metrics_is_a_solver_error(tmp_path: Path) -> None:
    with pytest.raises(SolverError, match="metrics"):
        run_experiment(_inline(_no_metrics), budget="smoke", executor="serial", out_dir=tmp_path)
    assert not (tmp_path / "inline" / "results.json").exists()


def test_unpicklable_trial_is_refused_before_running(tmp_path: Path) -> None:
    exp = _inline(lambda config, i, seed: {"metrics": {"estimate": 1.0}})
    with pytest.raises(ConfigError, match="serial"):
        run_experiment(exp, budget="smoke", executor="process", out_dir=tmp_path)
    # the serial executor runs it
    assert run_experiment(exp, budget="smoke", executor="serial", out_dir=tmp_path).metrics[
        "mean"] == 1.0


def test_config_mismatch_on_resume(tmp_path: Path) -> None:
    run_experiment("toy-mean", budget="smoke", trials=2, executor="serial", out_dir=tmp_path)
    for budget, trials, seed in (("smoke", 2, 1), ("smoke", 3, 0), ("default", 2, 0)):
        with pytest.raises(ConfigError, match="--out"):
            run_experiment("toy-mean", budget=budget, trials=trials, seed=seed,
                           executor="serial", out_dir=tmp_path)
    # same config: everything is loaded, nothing recomputed, results identical
    again = run_experiment("toy-mean", budget="smoke", trials=2, executor="serial",
                           out_dir=tmp_path)
    assert again.n_resumed == 2


def test_partial_folder_resumes_without_recomputing(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "log.txt"
    monkeypatch.setenv("OCSKILLS_TOY_LOG", str(log))
    kwargs: dict[str, Any] = {"budget": "smoke", "trials": 4, "executor": "serial",
                              "out_dir": tmp_path / "out"}
    monkeypatch.setitem(toy.TOY_SLEEP.budgets["smoke"], "sleep_s", 0.0)
    full = run_experiment("toy-sleep", **kwargs)
    (full.results_path).unlink()
    (tmp_path / "out" / "toy-sleep" / "trials" / "trial_0002.json").unlink()
    log.write_text("")
    resumed = run_experiment("toy-sleep", **kwargs)
    assert log.read_text().split() == ["2"]  # only the missing trial ran
    assert resumed.n_resumed == 3
    assert resumed.metrics == full.metrics and resumed.records == full.records


@pytest.mark.parametrize("bad", ["/proc/forbidden", "FILE/sub"])
def test_unwritable_output_fails_before_any_trial(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, bad: str
) -> None:
    log = tmp_path / "log.txt"
    monkeypatch.setenv("OCSKILLS_TOY_LOG", str(log))
    (tmp_path / "FILE").write_text("a file, not a folder")
    out = bad if bad.startswith("/") else str(tmp_path / bad)
    with pytest.raises(OutputError, match="output"):
        run_experiment("toy-sleep", budget="smoke", executor="serial", out_dir=out)
    assert not log.exists()


def test_bad_executor_and_workers(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="serial"):
        run_experiment("toy-mean", budget="smoke", executor="gpu", out_dir=tmp_path)
    with pytest.raises(ConfigError, match="workers"):
        run_experiment("toy-mean", budget="smoke", workers=0, out_dir=tmp_path)
    assert not (tmp_path / "toy-mean").exists()  # validated before touching the disk


def _figure_outside(records: Any, metrics: Any, out_dir: Path) -> list[Path]:
    path = out_dir.parent / "outside.png"
    path.write_bytes(b"not a figure")
    return [path]


def test_figures_must_be_written_into_the_given_folder(tmp_path: Path) -> None:
    exp = Experiment(
        name="bad-figures", description="figures in the wrong place",
        budgets={b: {"trials": 1, "samples": 10} for b in ("smoke", "default", "paper")},
        run_trial=toy.mean_trial, aggregate=toy.aggregate, make_figures=_figure_outside,
    )
    with pytest.raises(OutputError, match="make_figures"):
        run_experiment(exp, budget="smoke", executor="serial", out_dir=tmp_path)
    assert not (tmp_path / "bad-figures" / "results.json").exists()
    assert (tmp_path / "bad-figures" / "trials" / "trial_0000.json").is_file()


def test_summary_table_blanks() -> None:
    table = format_summary({"ours_only": 0.5, "both": 2}, {"both": 3.0, "thesis_only": "~0.9"})
    rows = [line.split() for line in table.splitlines()]
    assert rows[0] == ["metric", "ours", "thesis", "reference"]
    assert rows[2:] == [["ours_only", "0.5"], ["both", "2", "3"], ["thesis_only", "~0.9"]]
    # the blank 'ours' cell keeps the reference in its column
    assert table.splitlines()[-1].endswith("~0.9") and table.splitlines()[-1].count("  ") >= 2
