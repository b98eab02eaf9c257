"""``ch3-puddle`` at the smoke budget: the graph learner finds the maze's path; metrics, figures."""

from __future__ import annotations

from pathlib import Path

import pytest

from ocskills.experiments import run_experiment


def test_ch3_puddle_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch3-puddle", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    m = {k: v for k, v in result.metrics.items() if v is not None}
    assert set(m) == {"final_return_asg_mean", "nodes_asg", "final_return_ps10_mean",
                      "training_time_to_ps10_final_asg"}
    # after 60 s the greedy graph policy reaches the goal: a 0.8 x 0.8 maze costs at least
    # 1.6 s (-1.6), and holding still for the 10 s horizon would cost -10 (seen: -2.3)
    assert -5.0 < m["final_return_asg_mean"] < -1.0
    assert m["nodes_asg"] > 10
    assert m["final_return_ps10_mean"] <= m["final_return_asg_mean"]  # coarse PS is slower
    assert "training_time_to_ps10_final_asg" in m  # None (never reached) is left out above
    assert sorted(p.name for p in result.figures) == ["ch3_puddle_curves.png",
                                                       "ch3_puddle_graph.png"]
    for p in result.figures:
        assert p.stat().st_size > 10_000


def test_budget_values_are_checked() -> None:
    from ocskills.core.exceptions import ConfigError
    from ocskills.experiments.ch03_graphs.puddle import check_config

    good = {"checkpoints": [20, 40], "snapshot_times": [20], "grids": [10]}
    check_config(good)
    with pytest.raises(ConfigError, match="increase strictly"):
        check_config({**good, "checkpoints": [40, 20]})
    with pytest.raises(ConfigError, match="last checkpoint"):
        check_config({**good, "snapshot_times": [50]})
