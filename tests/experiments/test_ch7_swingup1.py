"""ch7-swingup1 at smoke: every metric, model vs MuJoCo, figures, budget checks, sweeps."""

from __future__ import annotations

from pathlib import Path

import pytest
from ch7_checks import smoke_curve_metrics

from ocskills.core.exceptions import ConfigError
from ocskills.experiments.ch07_templates.swingup1 import aggregate, check_config
from ocskills.experiments.framework.registry import get_experiment

METHODS = ("mt_tree", "mt_gauss", "flat")


def test_smoke_run_reports_every_metric(tmp_path: Path) -> None:
    result, m = smoke_curve_metrics("ch7-swingup1", tmp_path, METHODS)
    for method in METHODS:
        assert f"episodes_to_flat_final_{method}" in result.metrics  # None: never reached
    # flat reaches its own final return at the latest after all its episodes (2 x (2 + 1))
    assert m["episodes_to_flat_final_flat"] <= 6
    assert [p.name for p in result.figures] == ["ch7_swingup1_torques.png",
                                                "ch7_swingup1_curves.png"]


def test_aggregate_on_hand_made_records() -> None:
    # two trials, curves over 5 cycles of 3 episodes; flat ends at mean -5
    def run(curve: list[float]) -> dict[str, object]:
        return {"returns": curve, "episodes": [3, 6, 9, 12, 15], "mujoco_return": curve[-1]}

    records = [
        {"runs": {"mt_tree": run([-9.0, -7.0, -4.0, -3.0, -2.0]),
                  "flat": run([-6.0, -5.0, -5.0, -5.0, -4.0])}},
        {"runs": {"mt_tree": run([-9.0, -8.0, -6.0, -4.0, -4.0]),
                  "flat": run([-6.0, -6.0, -6.0, -6.0, -6.0])}},
    ]
    m = aggregate(records, {})
    assert m["final_return_mt_tree_mean"] == pytest.approx(-3.0)
    assert m["final_return_mt_tree_std"] == pytest.approx(1.0)
    assert m["best_return_mt_tree"] == pytest.approx(-3.0)  # max of the mean curve
    assert m["early_return_mt_tree_mean"] == pytest.approx(-9.0)  # first fifth: 1 cycle
    assert m["final_return_flat_mean"] == pytest.approx(-5.0)
    # mean MT curve -9, -7.5, -5, -3.5, -3: first >= -5 after 9 episodes; flat's own: 15
    assert m["episodes_to_flat_final_mt_tree"] == 9.0
    assert m["episodes_to_flat_final_flat"] == 15.0  # its mean curve -6, -5.5, ..., -5


def test_budgets_and_bad_config() -> None:
    exp = get_experiment("ch7-swingup1")
    assert exp.budgets["default"]["c2"] == 0.075
    assert exp.budgets["paper"]["episodes"] == 50
    assert exp.budgets["paper"]["lambda_sweep"] and exp.budgets["paper"]["n_min_sweep"]
    base = dict(exp.budgets["smoke"])
    with pytest.raises(ConfigError, match="methods must not repeat"):
        check_config({**base, "methods": ["flat", "flat"]})
    with pytest.raises(ConfigError, match="must not exceed N_opt"):
        check_config({**base, "n_opt": 10, "m_opt": 20})
