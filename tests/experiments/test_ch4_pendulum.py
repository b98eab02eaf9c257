"""ch4-pendulum at smoke: metric names, model vs MuJoCo, swing counting, bad options."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.experiments import run_experiment
from ocskills.experiments.ch04_lawer.learners import confidence_interval, jerk
from ocskills.experiments.ch04_lawer.pendulum import check_config, swingups
from ocskills.experiments.framework.registry import get_experiment
from ocskills.experiments.framework.schema import check_schema
from ocskills.tasks import make_task


def test_smoke_run_reports_every_metric(tmp_path: Path) -> None:
    result = run_experiment("ch4-pendulum", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    # a NaN metric is stored as None: leaving it out, a test on it fails as missing
    m = {key: value for key, value in result.metrics.items() if value is not None}
    for method in ("lawer", "cetree"):
        for key in ("final_return_{}_mean", "final_return_{}_std", "early_return_{}_mean",
                    "jerk_{}", "wall_time_{}_s", "swingups_{}"):
            assert np.isfinite(m[key.format(method)])
        # the same greedy policy on the RK4 model and the MuJoCo twin: round-off apart
        assert m[f"mujoco_gap_{method}"] < 1e-9 * abs(m[f"final_return_{method}_mean"])
    assert [p.name for p in result.figures] == ["ch4_pendulum.png"]


def test_swing_counting() -> None:
    task = make_task("pendulum-swingup")
    assert swingups(task, np.zeros((100, 1))) == -1.0  # hangs: never at the top
    # pumping energy with the full torque in the direction of motion gets there after swings
    x, u = np.array([np.pi, 0.0]), []
    for _ in range(150):
        a = np.array([5.0 if x[1] >= 0 else -5.0])
        u.append(a)
        x = task.dynamics.step(x, a)
    count = swingups(task, np.array(u))
    assert count >= 1 and count == int(count)


def test_statistics_helpers() -> None:
    assert jerk([[0.0], [1.0], [3.0]]) == pytest.approx(2.5, rel=1e-15)  # (1 + 4) / 2
    # t_{0.975, 3} = 3.182446 times std (ddof 1) 1.290994 over sqrt(4); 6 digits given
    assert confidence_interval([1.0, 2.0, 3.0, 4.0]) == pytest.approx(2.054260, rel=1e-6)
    assert confidence_interval([1.0]) == 0.0


def test_bad_options() -> None:
    config = dict(get_experiment("ch4-pendulum").budgets["smoke"])
    with pytest.raises(UnknownNameError, match="method"):
        check_config({**config, "methods": ["lawer", "dqn"]})
    with pytest.raises(ConfigError, match="methods must not repeat"):
        check_config({**config, "methods": ["lawer", "lawer"]})
    schema = get_experiment("ch4-pendulum").schema
    assert schema is not None
    with pytest.raises(ConfigError, match="cycles"):
        check_schema(schema, {**config, "cycles": 0})
