"""ch7-swingup2 at smoke: every metric, model vs MuJoCo, figures, the 2-link templates used."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from ch7_checks import smoke_curve_metrics

from ocskills.experiments.framework.registry import get_experiment

METHODS = ("mt_tree", "mt_gauss", "flat")


def test_smoke_run_reports_every_metric(tmp_path: Path) -> None:
    result, m = smoke_curve_metrics("ch7-swingup2", tmp_path, METHODS)
    for method in METHODS:
        assert f"episodes_to_flat_final_{method}" in result.metrics
    assert [p.name for p in result.figures] == ["ch7_swingup2_torques.png",
                                                "ch7_swingup2_curves.png"]
    trial = json.loads(next((tmp_path / "ch7-swingup2").glob("trials/*.json")).read_text())
    run = trial["record"]["runs"]["mt_tree"]
    torques = np.asarray(run["torques"])
    # templates start within the 2 s horizon (40 steps at 50 ms); m5, once chosen, runs its
    # whole 2 s hold ("m5 is always the final template and runs for 20 s")
    templates = run["templates"]
    assert torques.shape[1] == 2
    assert torques.shape[0] == round(sum(t["duration_s"] for t in templates) / 0.05)
    assert all(t["start_s"] < 2.0 - 1e-9 for t in templates)
    if templates[-1]["template"] == "m5":
        assert abs(templates[-1]["duration_s"] - 2.0) < 1e-9
    else:
        assert torques.shape[0] == 40
    assert np.all(np.abs(torques) <= 10.0)
    first = run["templates"][0]
    assert first["template"] == "m0" and len(first["parameters"]) == 5


def test_budgets_follow_the_thesis() -> None:
    exp = get_experiment("ch7-swingup2")
    paper = exp.budgets["paper"]
    assert paper["episodes"] == 50 and paper["n_min"] == 8 and paper["eta_exp"] == 25.0
    assert paper["D"] == [6.36, 2.38, 3.18, 1.06] and paper["tau"] == 4.0
    assert paper["methods"] == ["mt_tree", "flat"]
    assert exp.reference == {"best_return_mt_tree": -15.6, "best_return_flat": -28.7}
