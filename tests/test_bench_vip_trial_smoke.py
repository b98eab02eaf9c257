"""Smoke tests of benchmarks/bench_vip_trial.py and of the push bound of balance2_feasibility.py.

No timing assertions: timing belongs in the benchmark's output only.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _feasibility() -> ModuleType:
    spec = importlib.util.spec_from_file_location("balance2_feasibility",
                                                  BENCH / "balance2_feasibility.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_vip_trial_runs_at_the_smoke_budget() -> None:
    proc = subprocess.run([sys.executable, str(BENCH / "bench_vip_trial.py"), "--budget",
                           "smoke"], capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    line = re.search(r"CPU ([\d.]+) s \(wall ([\d.]+) s\) for (\d+) episodes: .*estimates "
                     r"(\d+) %, roll-outs (\d+) %", proc.stdout)
    assert line, proc.stdout
    assert int(line.group(3)) == 60  # the smoke budget's n_episodes
    assert float(line.group(1)) > 0
    assert int(line.group(4)) + int(line.group(5)) <= 101  # shares of one CPU time
    assert "thesis VIP-diag trial 5400 s" in proc.stdout


def test_the_push_bound_separates_the_readings() -> None:
    # the README's diagnosis: 25 Ns at the shoulder cannot be stopped inside the torque limits
    # and the ranges of ch. 10.5.1 (bound 21.25 Ns), 25 Ns at the hip can
    feas = _feasibility()
    ranges = feas.JOINT_RANGES["ch10.5.1"]
    shoulder = feas.Balance2Push(ranges="ch10.5.1", push_frame="torso_tip")
    hip = feas.Balance2Push(ranges="ch10.5.1", push_frame="hip")
    assert not feas.recoverable(shoulder, ranges, 25.0)
    assert feas.recoverable(shoulder, ranges, 15.0)
    assert feas.recoverable(hip, ranges, 25.0)
