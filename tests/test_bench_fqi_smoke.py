"""Smoke test of benchmarks/bench_fqi.py: the script runs in its quick mode.

No timing assertions: timing belongs in the benchmark's output only.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_fqi.py"
HEADER = re.compile(r"^\s+N\s+L\s+LAWER s\s+CE-Tree s\s+LAWER s/it\s+CE-Tree s/it\s+"
                    r"CE-Tree/LAWER$", re.MULTILINE)


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=300, check=False)


def test_prints_the_table(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    proc = _run("--quick", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert HEADER.search(proc.stdout), proc.stdout
    report: dict[str, Any] = json.loads(out.read_text())
    assert report["config"] == {"sizes": [200, 600], "iterations": 2, "seed": 0}
    rows = report["results"]
    # both methods on every size, in turns, on exactly N samples
    assert [(r["method"], r["n_samples"]) for r in rows] == [
        ("lawer", 200), ("cetree", 200), ("lawer", 600), ("cetree", 600)]
    for r in rows:
        assert r["finite"] and r["iterations"] == 2
        assert r["seconds"] > 0 and math.isclose(r["seconds_per_iteration"], r["seconds"] / 2,
                                                 rel_tol=1e-12)


def test_bad_options_exit_with_2() -> None:
    proc = _run("--iterations", "0")
    assert proc.returncode == 2 and "--iterations >= 1" in proc.stderr
