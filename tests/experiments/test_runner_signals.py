"""`ocskills reproduce` as a process: concurrent runs into one folder, SIGTERM, SIGINT, SIGKILL.

Each test starts the toy-gate experiment (tests/experiments/toy_experiments.py: 4 trials; trial
0 finishes at once, trials 1-3 wait until the test creates the gate file) as a subprocess, so
the run is busy for exactly as long as the test needs, however slow the machine.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

PLUGIN = Path(__file__).with_name("toy_experiments.py")

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc and relies on PR_SET_PDEATHSIG")


def _command(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "ocskills.cli", "reproduce", "toy-gate", "--plugin",
            str(PLUGIN), "--budget", "smoke", "--executor", "process", "--workers", "2",
            "--out", str(out), "--no-progress", *extra]


def _env(gate: Path) -> dict[str, str]:
    return {**os.environ, "OCSKILLS_TOY_GATE": str(gate)}


def _default_sigint() -> None:
    """In the child before exec: SIGINT to its default action.

    An ignored SIGINT is inherited through exec, and Python then installs no KeyboardInterrupt
    handler; the test process may ignore it (a pytest-xdist worker was seen doing so during the
    whole suite), which would make the SIGINT case below test nothing but a hang.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(out: Path, gate: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(_command(out, *extra), env=_env(gate), start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _wait_for_trials(proc: subprocess.Popen[str], out: Path, n: int) -> None:
    trials = out / "toy-gate" / "trials"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if trials.is_dir() and len(list(trials.glob("trial_*.json"))) >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"the run ended or stalled before {n} trials (rc {proc.poll()})")


def _children(pid: int) -> set[int]:
    """Live processes whose parent is ``pid`` (from /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_gone(pids: set[int], timeout_s: float = 10.0) -> set[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        alive = {p for p in pids if _alive(p)}
        if not alive:
            return alive
        time.sleep(0.05)
    return {p for p in pids if _alive(p)}


def _kill_group(proc: subprocess.Popen[str]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def test_second_run_into_the_same_folder_is_refused_at_once(tmp_path: Path) -> None:
    """The issue's reproduction: one run busy, then another seed and trial count, then the
    same command, into the same --out: both refused at once, the first run's files intact."""
    out, gate = tmp_path / "out", tmp_path / "gate"
    first = _start(out, gate, "--seed", "0")
    try:
        _wait_for_trials(first, out, 1)
        probes = [subprocess.Popen(_command(out, *args), env=_env(gate), text=True,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
                  for args in (("--trials", "1", "--seed", "1"), ("--seed", "0"))]
        (other_code, other_err), (same_code, same_err) = [
            (p.wait(timeout=120), p.communicate()[1]) for p in probes]
        assert first.poll() is None  # the gate keeps it running
        assert other_code == 2 and other_err.count("\n") == 1, other_err
        assert f"in use by process {first.pid}" in other_err
        assert same_code == 2 and f"in use by process {first.pid}" in same_err  # no duplicate
        gate.touch()
        assert first.wait(timeout=120) == 0
    finally:
        _kill_group(first)
    results = json.loads((out / "toy-gate" / "results.json").read_text())
    assert results["seed"] == 0 and results["n_trials"] == 4
    trials = sorted((out / "toy-gate" / "trials").glob("trial_*.json"))
    assert [json.loads(p.read_text())["config"]["seed"] for p in trials] == [0] * 4
    assert not (out / "toy-gate" / ".lock").exists()
    again = subprocess.run(_command(out, "--seed", "0"), env=_env(gate), capture_output=True,
                           text=True, timeout=120)
    assert again.returncode == 0 and "4 resumed" in again.stdout, again.stderr


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_sigint_stop_the_workers_and_keep_the_trials(
    tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    """The signal goes to the main process only (as `kill PID` or a scheduler sends it)."""
    out, gate = tmp_path / "out", tmp_path / "gate"
    proc = _start(out, gate)
    try:
        _wait_for_trials(proc, out, 1)
        workers = _children(proc.pid)
        assert workers, "the process executor started no worker"
        proc.send_signal(sig)
        assert proc.wait(timeout=60) == code  # the gated trials never finish: not waited for
        err = proc.stderr.read() if proc.stderr else ""
        assert "interrupted; finished trials are kept" in err and "Traceback" not in err
        assert _wait_gone(workers) == set()
    finally:
        _kill_group(proc)
    folder = out / "toy-gate"
    assert not (folder / "results.json").exists() and not (folder / ".lock").exists()
    assert [p.name for p in (folder / "trials").glob("trial_*.json")] == ["trial_0000.json"]
    gate.touch()
    rerun = subprocess.run(_command(out), env=_env(gate), capture_output=True, text=True,
                           timeout=120)
    assert rerun.returncode == 0 and "1 resumed" in rerun.stdout, rerun.stderr


def test_sigkill_of_the_main_process_kills_the_workers(tmp_path: Path) -> None:
    out, gate = tmp_path / "out", tmp_path / "gate"
    proc = _start(out, gate)
    try:
        _wait_for_trials(proc, out, 1)
        workers = _children(proc.pid)
        assert workers
        proc.kill()  # the main process only: its workers must not outlive it
        proc.wait()
        assert _wait_gone(workers) == set()
    finally:
        _kill_group(proc)
