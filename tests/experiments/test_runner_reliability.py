"""The runner under hostile conditions, in-process: locks, leftovers, bugs, damaged files, Ray."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

from ocskills import cli
from ocskills.core.exceptions import ConfigError, FolderLockedError
from ocskills.core.io import atomic_write_json, temp_prefix
from ocskills.experiments import Experiment, TrialError, load_plugin, read_results, run_experiment
from ocskills.experiments.framework.lock import LOCK_NAME, FolderLock
from ocskills.experiments.framework.results import ResultsFolder

toy = load_plugin(Path(__file__).with_name("toy_experiments.py"))


def _bad_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    (out_dir / "half.png").write_bytes(b"\x89PNG")  # a partial file, then a bug
    raise ZeroDivisionError("figure bug")


def _bad_aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[
        str, float]:
    return {"mean": records[0]["metrics"]["no such metric"]}


BAD_FIGURES = Experiment("toy-bad-figures", "figures raise", toy.TOY_MEAN.budgets,
                         toy.mean_trial, toy.aggregate, make_figures=_bad_figures)
BAD_AGGREGATE = Experiment("toy-bad-aggregate", "aggregate raises", toy.TOY_MEAN.budgets,
                           toy.mean_trial, _bad_aggregate)


def _run(out: Path, **kwargs: Any) -> Any:
    options: dict[str, Any] = {"budget": "smoke", "executor": "serial", "out_dir": out}
    return run_experiment(kwargs.pop("experiment", "toy-mean"), **{**options, **kwargs})


# --- the folder lock -------------------------------------------------------------------------


def test_locked_folder_is_refused_with_the_holders_pid(tmp_path: Path) -> None:
    """A live holder (another process) makes the run refuse at once, naming its PID."""
    folder = tmp_path / "toy-mean"
    folder.mkdir()
    code = ("import fcntl, os, sys, time; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT);"
            "fcntl.flock(fd, fcntl.LOCK_EX); os.write(fd, b'%d' % os.getpid());"
            "print('locked', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(folder / LOCK_NAME)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        start = time.monotonic()
        with pytest.raises(FolderLockedError, match=f"process {holder.pid}") as info:
            _run(tmp_path)
        assert time.monotonic() - start < 5.0  # refused at once, not after waiting
        assert info.value.pid == holder.pid
        assert not list((folder / "trials").glob("trial_*.json"))  # no work was done
    finally:
        holder.kill()
        holder.wait()
    # the holder died: its lock file is stale, and the next run takes it over
    assert (folder / LOCK_NAME).exists()
    result = _run(tmp_path)
    assert result.n_resumed == 0 and not (folder / LOCK_NAME).exists()


def test_lock_is_exclusive_within_one_process_and_released(tmp_path: Path) -> None:
    first, second = FolderLock(tmp_path), FolderLock(tmp_path)
    with first:
        assert (tmp_path / LOCK_NAME).read_text().strip() == str(os.getpid())
        with pytest.raises(FolderLockedError, match=str(os.getpid())):
            second.acquire()  # flock conflicts between descriptors of one process, too
    assert not first.held and not (tmp_path / LOCK_NAME).exists()
    with second:
        assert second.held


def test_temporary_files_are_named_per_process(tmp_path: Path) -> None:
    """Another process' in-flight temporary file looks different from ours."""
    assert temp_prefix("results.json") == f".results.json.{os.getpid()}."
    folder = ResultsFolder(tmp_path, "toy-mean")
    folder.prepare()
    ours = folder.trials_dir / f"{temp_prefix('trial_0000.json')}abcdefgh.tmp"
    theirs = folder.trials_dir / ".trial_0001.json.999999999.abcdefgh.tmp"
    for path in (ours, theirs):
        path.write_text("{")
    with folder.lock():
        removed = folder.remove_stale()
    assert removed == [theirs] and ours.exists() and not theirs.exists()


def test_resume_removes_a_killed_runs_figure_folder(tmp_path: Path) -> None:
    """SIGKILL while drawing leaves .figures-PID-XXXX/ with a partial PNG; the resume removes
    it, keeps the trials and draws the figures again."""
    first = _run(tmp_path)
    stale = first.results_path.parent / ".figures-999999999-abcd1234"
    stale.mkdir()
    (stale / "estimates.png").write_bytes(b"\x89PNG partial")
    old_style = first.results_path.parent / ".figures-abcd1234"  # before PIDs were in the name
    old_style.mkdir()
    again = _run(tmp_path)
    assert again.n_resumed == 4
    assert not stale.exists() and not old_style.exists()
    assert [p.name for p in again.figures] == ["estimates.png"]


# --- failures leave nothing behind, bugs are not disguised ------------------------------------


def test_a_failing_first_trial_leaves_no_folders(tmp_path: Path) -> None:
    out = tmp_path / "new" / "out"
    with pytest.raises(TrialError, match=r"trial 0 \(seed 3757552657\) of experiment"):
        _run(out, experiment="toy-fail", overrides={"fail_at": 0}, trials=1)
    assert not (tmp_path / "new").exists()  # every folder the run created is gone


def test_a_failing_later_trial_keeps_the_finished_ones(tmp_path: Path) -> None:
    with pytest.raises(TrialError, match=r"trial 2 \(seed 3241444873\) of experiment"):
        _run(tmp_path, experiment="toy-fail")
    trials = sorted(p.name for p in (tmp_path / "toy-fail" / "trials").iterdir())
    assert trials == ["trial_0000.json", "trial_0001.json"]
    assert not (tmp_path / "toy-fail" / LOCK_NAME).exists()


def test_figure_bug_propagates_unchanged_and_leaves_no_partial_png(tmp_path: Path) -> None:
    with pytest.raises(ZeroDivisionError, match="figure bug") as info:
        _run(tmp_path, experiment=BAD_FIGURES)
    assert any("toy-bad-figures" in note for note in info.value.__notes__)
    folder = tmp_path / "toy-bad-figures"
    assert sorted(p.name for p in folder.iterdir()) == ["trials"]  # no PNG, no temp folder
    assert len(list((folder / "trials").glob("trial_*.json"))) == 4


def test_aggregate_bug_propagates_unchanged(tmp_path: Path) -> None:
    with pytest.raises(KeyError, match="no such metric") as info:
        _run(tmp_path, experiment=BAD_AGGREGATE)
    assert any("aggregate of experiment 'toy-bad-aggregate'" in n for n in info.value.__notes__)
    assert not (tmp_path / "toy-bad-aggregate" / "results.json").exists()


# --- damaged and mismatching folders ------------------------------------------------------------


def test_truncated_results_file_is_reported_as_damaged(tmp_path: Path) -> None:
    first = _run(tmp_path)
    text = first.results_path.read_text()
    first.results_path.write_text(text[: len(text) // 2])
    with pytest.warns(UserWarning, match="damaged results.json"):
        again = _run(tmp_path)
    assert again.n_resumed == 4
    assert read_results(again.results_path)["metrics"] == first.metrics


def test_refusal_names_each_difference_once(tmp_path: Path) -> None:
    _run(tmp_path, trials=2)
    with pytest.raises(ConfigError, match=r"results\.json in") as info:
        _run(tmp_path, trials=3, overrides={"samples": 300})
    text = str(info.value)
    assert "trials 2 here, 3 in this run" in text
    assert "samples 200 here, 300 in this run" in text
    assert text.count("trials 2 here") == 1 and text.count("belongs to another") == 1


def test_refusal_for_another_budget_lists_the_trial_count_once(tmp_path: Path) -> None:
    """Another budget changes the trial count twice over (run and budget default)."""
    _run(tmp_path)
    with pytest.raises(ConfigError, match=r"results\.json in") as info:
        _run(tmp_path, budget="default")
    text = str(info.value)
    assert "budget 'smoke' here, 'default' in this run" in text
    assert text.count("trials 4 here, 6 in this run") == 1
    assert "samples 200 here, 400 in this run" in text


def test_the_other_runs_trial_files_are_not_touched(tmp_path: Path) -> None:
    """A refused run deletes nothing: the folder's trial files stay as they were."""
    _run(tmp_path, trials=2)
    trials = tmp_path / "toy-mean" / "trials"
    before = {p.name: p.read_bytes() for p in trials.iterdir()}
    with pytest.raises(ConfigError, match=r"results\.json in"):
        _run(tmp_path, trials=1, seed=1)
    assert {p.name: p.read_bytes() for p in trials.iterdir()} == before


# --- Ray: one-line user errors --------------------------------------------------------------


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = cli.main(argv)
    return code, capsys.readouterr().err


def test_ray_missing_is_one_line_exit_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    code, err = _cli(["reproduce", "toy-mean", "--budget", "smoke", "--executor", "ray",
                      "--out", str(tmp_path / "out")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "pip install 'ocskills[ray]'" in err
    assert not (tmp_path / "out").exists()


def test_unreachable_ray_address_is_one_line_exit_2_within_the_timeout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("ray")
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")  # nothing listens on port 1
    monkeypatch.setenv("OCSKILLS_RAY_TIMEOUT", "2")
    start = time.monotonic()
    code, err = _cli(["reproduce", "toy-mean", "--budget", "smoke", "--executor", "ray",
                      "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and time.monotonic() - start < 10.0
    assert err.count("\n") == 1 and "RAY_ADDRESS=127.0.0.1:1" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["0", "-1", "nan", "soon"])
def test_bad_ray_timeout_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
    value: str,
) -> None:
    monkeypatch.setenv("OCSKILLS_RAY_TIMEOUT", value)
    code, err = _cli(["reproduce", "toy-mean", "--budget", "smoke", "--executor", "ray",
                      "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and "OCSKILLS_RAY_TIMEOUT" in err and err.count("\n") == 1


def test_results_file_of_another_pid_in_progress_survives_prepare(tmp_path: Path) -> None:
    """prepare() alone (without the lock) deletes no temporary file at all."""
    folder = ResultsFolder(tmp_path, "toy-mean")
    folder.prepare()
    theirs = folder.path / ".results.json.999999999.abcdefgh.tmp"
    theirs.write_text("{")
    folder.prepare()
    assert theirs.exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        atomic_write_json(folder.path / "x.json", {"a": 1})
    assert json.loads((folder.path / "x.json").read_text()) == {"a": 1}
