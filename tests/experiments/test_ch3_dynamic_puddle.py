"""``ch3-dynamic-puddle`` at the smoke budget, and the 90 % training-time reading."""

from __future__ import annotations

from pathlib import Path

from ocskills.experiments import run_experiment
from ocskills.experiments.ch03_graphs.dynamic_puddle import time_to_fraction


def test_time_to_ninety_percent_of_the_improvement() -> None:
    t = [10.0, 20.0, 30.0, 40.0]
    # R_0 = -10, R_final = -1: the threshold is -10 + 0.9 * 9 = -1.9
    assert time_to_fraction(t, [-10.0, -5.0, -1.5, -1.0]) == 30.0
    assert time_to_fraction(t, [-10.0, -5.0, -2.0, -1.0]) == 40.0
    assert time_to_fraction(t, [-3.0, -3.0, -3.0, -3.0]) == 10.0  # no improvement: at once
    assert time_to_fraction(t, [-1.0, -4.0, -1.5, -2.0]) == 10.0  # got worse: the first


def test_ch3_dynamic_puddle_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch3-dynamic-puddle", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    m = {k: v for k, v in result.metrics.items() if v is not None}  # every metric has a value
    assert set(m) == {"final_return_asg_mean", "final_return_rbf_mean",
                      "training_time_to_90pct_asg", "training_time_to_90pct_rbf"}
    # after 30 s the graph learner has no experienced path yet: its greedy policy holds still
    # at the start, 5 s of the quadratic cost (-3.25), while RBF Q-learning with
    # 5 x 5 x 3 x 3 centers runs into the borders (seen -38)
    assert m["final_return_asg_mean"] > m["final_return_rbf_mean"]
    assert result.records[0]["curves"]["asg"][-1] > -10.0
    assert m["training_time_to_90pct_asg"] in (10.0, 20.0, 30.0)
    assert sorted(p.name for p in result.figures) == ["ch3_dynamic_puddle_curves.png",
                                                       "ch3_dynamic_puddle_graph.png"]
