"""ch4-acrobot, ch4-puddle2d and ch4-puddle3d at smoke: metrics, figures, MuJoCo gap, budgets."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment
from ocskills.experiments.framework.registry import get_experiment
from ocskills.experiments.framework.schema import check_schema

METRICS = ("final_return_{}_mean", "final_return_{}_std", "early_return_{}_mean", "jerk_{}",
           "wall_time_{}_s")


def finite(metrics: Mapping[str, float | None], key: str) -> float:
    """The metric ``key``, failing the test if it is missing, None (NaN) or infinite."""
    value = metrics[key]
    assert value is not None and np.isfinite(value), f"{key} = {value}"
    return float(value)


def test_acrobot_smoke_metrics_figure_and_mujoco_gap(tmp_path: Path) -> None:
    result = run_experiment("ch4-acrobot", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    m = result.metrics
    for method in ("lawer", "cetree"):
        for key in METRICS:
            finite(m, key.format(method))
        # the same greedy policy on the RK4 model and the MuJoCo twin: round-off apart
        gap = finite(m, f"mujoco_gap_{method}")
        assert gap < 1e-9 * abs(finite(m, f"final_return_{method}_mean"))
    assert [p.name for p in result.figures] == ["ch4_acrobot.png"]
    assert result.figures[0].stat().st_size > 0


@pytest.mark.parametrize("dim", [2, 3])
def test_puddle_smoke_metrics_and_figure(tmp_path: Path, dim: int) -> None:
    result = run_experiment(f"ch4-puddle{dim}d", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    m = result.metrics
    for method in ("lawer", "cetree"):
        for key in METRICS:
            finite(m, key.format(method))
        assert f"mujoco_gap_{method}" not in m  # a point mass: no MuJoCo twin
    # |F_i| <= 2 N: the mean squared change of the force per step is at most (2 * 2)^2 * dim
    assert 0.0 <= finite(m, "jerk_cetree") <= 16.0 * dim
    assert [p.name for p in result.figures] == [f"ch4_puddle{dim}d.png"]
    record = result.records[0]
    actions = np.asarray(record["runs"]["lawer"]["actions"])
    assert actions.shape[1] == dim and np.all(np.abs(actions) <= 2.0)


#: The thesis' settings (Sec. 4.5.2, 4.5.3): L, D, D_A, episodes per cycle and their length.
THESIS = {
    "ch4-acrobot": {"iterations": 100, "D": [20.0, 23.6, 10.0, 10.5], "D_A": [2.0],
                    "n_fixed": 25, "n_random": 25, "n_steps": 100},
    "ch4-puddle2d": {"iterations": 50, "D": [10.0, 10.0, 2.5, 2.5], "D_A": [2.5, 2.5],
                     "n_fixed": 20, "n_random": 20, "n_steps": 50},
    "ch4-puddle3d": {"iterations": 50, "D": [8.0, 8.0, 8.0, 2.0, 2.0, 2.0],
                     "D_A": [1.0, 1.0, 1.0], "n_fixed": 20, "n_random": 20, "n_steps": 50},
}


@pytest.mark.parametrize(
    ("name", "n_s", "n_a"), [("ch4-acrobot", 4, 1), ("ch4-puddle2d", 4, 2), ("ch4-puddle3d", 6, 3)]
)
def test_thesis_settings_and_kernel_sizes(name: str, n_s: int, n_a: int) -> None:
    exp = get_experiment(name)
    paper = exp.budgets["paper"]
    assert {k: paper[k] for k in THESIS[name]} == THESIS[name]
    assert len(paper["D"]) == n_s and len(paper["D_A"]) == n_a
    assert exp.schema is not None
    for budget in exp.budgets.values():
        check_schema(exp.schema, budget)
    with pytest.raises(ConfigError, match="D_A"):  # one kernel width per action variable
        check_schema(exp.schema, {**paper, "D_A": [2.0] * (n_a + 1)})
    assert exp.check_config is not None
    with pytest.raises(ConfigError, match="methods must not repeat"):
        exp.check_config({**paper, "methods": ["lawer", "lawer"]})


def test_puddle_dimension_fixed_by_name() -> None:
    exp = get_experiment("ch4-puddle2d")
    assert exp.schema is not None
    with pytest.raises(ConfigError, match="dim"):
        check_schema(exp.schema, {**exp.budgets["smoke"], "dim": 3})
