"""The `ocskills` command line: subcommands, output and exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import ocskills
from ocskills.cli import main
from ocskills.experiments import (
    Experiment,
    experiment_names,
    get_experiment,
    load_plugin,
    register,
    unregister,
)
from ocskills.robots.catalog import robot_names

PLUGIN = Path(__file__).parent / "experiments" / "toy_experiments.py"
toy = load_plugin(PLUGIN)
Capture = pytest.CaptureFixture[str]


def _reproduce(capsys: Capture, *args: str) -> tuple[int, str, str]:
    code = main(["reproduce", *args, "--no-progress"])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_version(capsys: Capture) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"ocskills {ocskills.__version__}"


def test_list_shows_names_descriptions_and_budgets(capsys: Capture) -> None:
    assert main(["list", "--plugin", str(PLUGIN)]) == 0
    out = capsys.readouterr().out
    assert "toy-mean" in out and "estimate the mean of N(1.5, 1)" in out
    assert "smoke    trials=4, samples=200" in out
    assert "paper    trials=20, samples=600" in out


def test_reproduce_prints_summary_and_writes_results(tmp_path: Path, capsys: Capture) -> None:
    code, out, err = _reproduce(capsys, "toy-mean", "--budget", "smoke", "--executor", "serial",
                                "--seed", "5", "--out", str(tmp_path))
    assert code == 0, err
    data = json.loads((tmp_path / "toy-mean" / "results.json").read_text())
    lines = out.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("metric"))
    assert lines[header].split() == ["metric", "ours", "thesis", "reference"]
    rows = {line.split()[0]: line.split()[1:] for line in lines[header + 2: header + 5]}
    assert rows["mean"] == [f"{data['metrics']['mean']:.6g}", "1.5"]
    assert rows["abs_error"] == [f"{data['metrics']['abs_error']:.6g}"]  # no thesis value: blank
    assert "estimates.png" in out


def test_reproduce_default_executor_is_process(tmp_path: Path, capsys: Capture) -> None:
    code, out, err = _reproduce(capsys, "toy-mean", "--budget", "smoke", "--trials", "2",
                                "--out", str(tmp_path))
    assert code == 0, err
    data = json.loads((tmp_path / "toy-mean" / "results.json").read_text())
    assert (data["executor"], data["workers"], data["n_trials"]) == ("process", 2, 2)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["no-such-exp"], "unknown experiment 'no-such-exp'; valid experiment names: "),
        (["toy-mean", "--budget", "huge"], "unknown budget 'huge'"),
        (["toy-mean", "--trials", "0"], "trials must be an integer >= 1, got 0"),
        (["toy-mean", "--trials", "-3"], "trials must be an integer >= 1, got -3"),
        (["toy-mean", "--seed", "-1"], "seed must be"),
        (["toy-mean", "--executor", "gpu"], "unknown executor 'gpu'"),
        (["toy-mean", "--out", "/proc/forbidden"], "/proc/forbidden"),
        (["toy-mean", "--set", "nope=1"],
         "unknown config key 'nope'; valid config key names: samples, trials; experiment "
         "'toy-mean', budget 'default' has these keys"),
        (["toy-mean", "--set", "samples=many"],
         "config key 'samples' expects an integer like the budget's 400, got 'many' (str)"),
        (["toy-mean", "--set", "samples=[1]"], "expects an integer"),
        (["toy-mean", "--set", "samples"], "--set expects KEY=VALUE"),
        (["toy-mean", "--set", "=5"], "--set expects KEY=VALUE"),
        (["toy-mean", "--trials", "2", "--set", "trials=3"], "trials is given twice"),
        # the experiments' own option checks run before any work (not inside a worker)
        (["ch8-balance4", "--budget", "smoke", "--set", "push_model=hip", "--executor",
          "process"], "unknown push model 'hip'; valid push model names: shoulder, table"),
        (["ch8-balance4", "--budget", "smoke", "--set", "dmp_tracker=pd"],
         "unknown DMP tracker 'pd'"),
        (["ch8-viapoint", "--budget", "smoke", "--set", "dmp_spacing=log"], "dmp_spacing"),
    ],
)
def test_user_errors_exit_2_with_one_line(
    capsys: Capture, tmp_path: Path, args: list[str], message: str
) -> None:
    extra = [] if "--executor" in args else ["--executor", "serial"]
    extra += [] if "--out" in args else ["--out", str(tmp_path)]
    code, out, err = _reproduce(capsys, *args, *extra)
    assert code == 2
    assert err.startswith("error: ") and message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    if args[0] == "no-such-exp":
        assert "toy-mean" in err
    assert not (tmp_path / "toy-mean" / "results.json").exists()


def test_failing_trial_exits_1(tmp_path: Path, capsys: Capture) -> None:
    code, _, err = _reproduce(capsys, "toy-fail", "--budget", "smoke", "--executor", "serial",
                              "--out", str(tmp_path))
    assert code == 1
    assert "error: trial 2 (seed" in err and "ZeroDivisionError: toy failure" in err
    assert not (tmp_path / "toy-fail" / "results.json").exists()


def test_config_mismatch_exits_2(tmp_path: Path, capsys: Capture) -> None:
    base = ["toy-mean", "--budget", "smoke", "--executor", "serial", "--out", str(tmp_path)]
    assert _reproduce(capsys, *base)[0] == 0
    code, _, err = _reproduce(capsys, *base, "--seed", "7")
    assert code == 2 and "another run configuration" in err and "--out" in err


def test_set_overrides_a_budget_entry(tmp_path: Path, capsys: Capture) -> None:
    base = ["toy-mean", "--budget", "smoke", "--executor", "serial", "--out", str(tmp_path)]
    code, out, err = _reproduce(capsys, *base, "--set", "samples=300", "--set", "trials=2")
    assert code == 0, err
    assert out.startswith("toy-mean: budget smoke, set samples=300 trials=2, seed 0, 2 trials")
    data = json.loads((tmp_path / "toy-mean" / "results.json").read_text())
    assert data["overrides"] == {"samples": 300, "trials": 2}
    assert data["config"]["sizes"]["samples"] == 300 and data["n_trials"] == 2
    # the same numbers as the Python API with the same overrides (exact: same seeds)
    from ocskills.experiments import run_experiment

    api = run_experiment("toy-mean", budget="smoke", trials=2, executor="serial",
                         out_dir=tmp_path / "api", overrides={"samples": 300})
    assert data["metrics"] == api.metrics
    # another value in the same folder is refused, naming the difference and --out
    code, _, err = _reproduce(capsys, *base, "--set", "samples=250", "--set", "trials=2")
    assert code == 2 and "samples 300 here, 250 in this run" in err and "--out" in err
    assert len(err.strip().splitlines()) == 1


def test_reproduce_help_documents_set(capsys: Capture) -> None:
    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "--set KEY=VALUE" in out and "VALUE is JSON" in out and "plain string" in out


def test_entry_point_in_a_subprocess(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "ocskills.cli", "reproduce", "toy-mean", "--plugin", str(PLUGIN),
         "--out", "/proc/forbidden"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert run.stderr.startswith("error: ") and "Traceback" not in run.stderr


def test_demo_runs_the_registered_demo(tmp_path: Path, capsys: Capture) -> None:
    experiment_names()  # load the built-in catalog first, then swap its demo for a toy one
    original = get_experiment("demo") if "demo" in experiment_names() else None
    unregister("demo")
    try:
        assert main(["demo", "--out", str(tmp_path)]) == 2  # no demo registered
        assert "unknown experiment 'demo'" in capsys.readouterr().err
        register(Experiment(name="demo", description="toy demo",
                            budgets={b: {"trials": 2, "samples": 50} for b in
                                     ("smoke", "default", "paper")},
                            run_trial=toy.mean_trial, aggregate=toy.aggregate))
        assert main(["demo", "--out", str(tmp_path)]) == 0
    finally:
        unregister("demo")
        if original is not None:
            register(original)
    assert (tmp_path / "demo" / "results.json").is_file()
    assert str(tmp_path / "demo" / "results.json") in capsys.readouterr().out


def test_models_lists_robots_and_writes(capsys: Capture, monkeypatch: pytest.MonkeyPatch,
                                        tmp_path: Path) -> None:
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()] == list(robot_names())
    import ocskills.robots.model_files as model_files

    written = [tmp_path / "pendulum.urdf"]
    monkeypatch.setattr(model_files, "write_models", lambda: written)  # keep models/ untouched
    assert main(["models", "--write"]) == 0
    assert f"wrote {written[0]}" in capsys.readouterr().out
