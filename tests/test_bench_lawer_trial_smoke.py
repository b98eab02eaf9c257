"""Smoke test of benchmarks/bench_lawer_trial.py on a tiny trial (no timing assertions)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_lawer_trial.py"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=300, check=False)


def test_both_paths_learn_the_same_trial(tmp_path: Path) -> None:
    out = tmp_path / "trial.json"
    proc = _run("--cycles", "1", "--iterations", "2", "--reference", "--threads", "2",
                "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "numpy / compiled total:" in proc.stdout
    trials: list[dict[str, Any]] = json.loads(out.read_text())["trials"]
    assert [t["path"] for t in trials] == ["compiled", "numpy"]
    for t in trials:
        assert t["n_samples"] == 1500  # 10 episodes of 150 steps
        parts = t["collect_s"] + t["fit_s"] + t["evaluate_s"]
        assert math.isclose(parts, t["seconds"], rel_tol=1e-9)
        assert t["cpu_s"] > 0
    # the same learner up to the kernel's round-off (2 iterations on the same data)
    assert math.isclose(trials[0]["final_return"], trials[1]["final_return"], rel_tol=1e-9)


def test_bad_options_exit_with_2() -> None:
    proc = _run("--cycles", "0")
    assert proc.returncode == 2 and "--cycles, --iterations and --threads >= 1" in proc.stderr
    proc = _run("--threads", "0")
    assert proc.returncode == 2 and "got 30, 150, 0" in proc.stderr
