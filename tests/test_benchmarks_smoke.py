"""Smoke tests of benchmarks/bench_planners.py: the script runs in its tiny mode.

No timing assertions: timing belongs in the benchmark's output only.
"""

from __future__ import annotations

import importlib
import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_planners.py"
HEADER = re.compile(r"^planner\s+iters\s+conv\s.*ms/iter\s+/croc", re.MULTILINE)


def _run(tmp_path: Path, *flags: str) -> tuple[str, dict[str, Any]]:
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", *flags, "--out", str(out)],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout, json.loads(out.read_text())


OURS = ["iLQG", "AICO", "iLQG reference", "AICO reference"]


def _check_rows(stdout: str, report: dict[str, Any], planners: list[str]) -> None:
    assert HEADER.search(stdout), stdout
    (case,) = report["cases"]  # --quick: one problem
    assert [r["planner"] for r in case["results"]] == planners
    assert case["config"]["horizon"] == 20 and case["config"]["max_iter"] == 2
    assert case["config"]["robot"] == "balancer4" and report["batch"] is None
    by_name = {r["planner"]: r for r in case["results"]}
    for name in ("iLQG", "AICO"):  # the compiled and the reference path: the same plan
        assert by_name[name]["cost"] == pytest.approx(by_name[f"{name} reference"]["cost"],
                                                      rel=1e-12)
    for r in case["results"]:
        assert r["planner"] in stdout
        assert r["iterations"] == 2  # the --quick budget; none converges in 2 iterations
        assert math.isfinite(r["cost"]) and r["cost"] > 0
        assert r["seconds_per_iter"] > 0
        # phase shares are fractions of the solve time that add up to 1 (1e-9)
        assert abs(sum(r["phase_shares"].values()) - 1.0) < 1e-9


def test_runs_without_the_peer(tmp_path: Path) -> None:
    stdout, report = _run(tmp_path, "--no-peer")
    _check_rows(stdout, report, OURS)
    results = report["cases"][0]["results"]
    assert all(r["ratio_to_peer"] is None for r in results)
    ilqg = results[0]
    # iLQG's trajectory is a rollout of its controls, which stay within the limits (1e-9)
    assert ilqg["defect"] < 1e-9 and ilqg["limit_excess"] == 0.0
    assert ilqg["cost"] == pytest.approx(ilqg["native_cost"], rel=1e-12)


def test_runs_against_crocoddyl(tmp_path: Path) -> None:
    pytest.importorskip("crocoddyl", reason="crocoddyl (extra `bench`) is not installed")
    stdout, report = _run(tmp_path)
    _check_rows(stdout, report, [*OURS, "crocoddyl BoxFDDP"])
    peer = report["cases"][0]["results"][4]
    assert peer["ratio_to_peer"] == pytest.approx(1.0, rel=1e-12)
    # crocoddyl's own cost equals our cost function on its trajectory (weights converted, 1e-9)
    assert peer["cost"] == pytest.approx(peer["native_cost"], rel=1e-9)
    assert peer["defect"] < 1e-9


def test_missing_peer_is_a_clear_error() -> None:
    """Without crocoddyl (blocked here) the full mode exits with 2 and names the extra."""
    code = (
        "import runpy, sys; sys.modules['crocoddyl'] = None; "
        f"sys.path.insert(0, {str(SCRIPT.parent)!r}); sys.argv = [{str(SCRIPT)!r}, '--quick']; "
        f"runpy.run_path({str(SCRIPT)!r}, run_name='__main__')"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 2
    assert "ocskills[bench]" in proc.stderr and "--no-peer" in proc.stderr


def test_peer_check_catches_a_wrong_weight_conversion(monkeypatch: pytest.MonkeyPatch) -> None:
    """The crocoddyl problem is verified against ours: a cost off by 2x is a ModelError."""
    pytest.importorskip("crocoddyl", reason="crocoddyl (extra `bench`) is not installed")
    import dataclasses

    from ocskills.core.exceptions import ModelError

    monkeypatch.syspath_prepend(str(SCRIPT.parent))
    bench_problem = importlib.import_module("bench_problem")
    peer = importlib.import_module("crocoddyl_peer")
    problem = bench_problem.build_problem(bench_problem.QUICK)
    croc = peer.load_crocoddyl()
    peer.build_crocoddyl_problem(croc, problem)  # the correct conversion passes
    wrong = dataclasses.replace(problem, Q=0.5 * problem.Q)  # e.g. forgetting the factor 2
    with pytest.raises(ModelError, match="weight conversion"):
        peer.build_crocoddyl_problem(croc, wrong)
