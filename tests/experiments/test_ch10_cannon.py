"""``ch10-cannon`` at the smoke budget: three learning curves, medians, the figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment
from ocskills.experiments.ch10_vip.cannon import check_config, miss_distance
from ocskills.experiments.framework.registry import get_experiment
from ocskills.tasks import make_task


def test_ch10_cannon_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch10-cannon", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    assert set(result.metrics) == {"final_distance_iproj", "final_distance_mproj",
                                   "final_distance_crkr"}
    rec = result.records[0]
    for method, run in rec["runs"].items():
        assert run["episodes"] == [0, 20, 40]
        d = np.asarray(run["distance"])
        # a miss distance is >= 0 and at most the 10 m range plus the longest shot (~20 m)
        assert np.all(d >= 0) and np.all(d < 25)
        assert result.metrics[f"final_distance_{method}"] == pytest.approx(d[-1])
        # the recorded final value is the miss of the recorded final parameters
        task = make_task("cannon")
        tests = np.asarray(rec["tests"])
        assert np.mean(miss_distance(task, tests, np.asarray(run["final_params"]))) == \
            pytest.approx(d[-1], rel=1e-12)
    assert [p.name for p in result.figures] == ["ch10_cannon.png"]
    assert result.figures[0].stat().st_size > 10_000


def test_ch10_cannon_config_checks() -> None:
    sizes = dict(get_experiment("ch10-cannon").sizes("default"))
    with pytest.raises(ConfigError, match="must be a multiple of popsize"):
        check_config({**sizes, "eval_every": 55})
    with pytest.raises(ConfigError, match="must be a multiple of eval_every"):
        check_config({**sizes, "n_episodes": 620})


def test_ch10_cannon_fd_baseline(tmp_path: Path) -> None:
    # the FD policy gradient runs after the other methods: with it, their curves are those of
    # the smoke run without it (same random streams), and it learns: 3000 episodes of the
    # default settings bring the test miss distance well below the untrained RBF policy's
    # (seeded; measured 3.3 m -> 0.62 m)
    plain = run_experiment("ch10-cannon", budget="smoke", executor="serial",
                           out_dir=tmp_path / "plain", progress=False)
    with_fd = run_experiment("ch10-cannon", budget="smoke", executor="serial",
                             out_dir=tmp_path / "fd", progress=False,
                             overrides={"fd_episodes": 3000, "eval_every": 20})
    assert "final_distance_fd" not in plain.metrics
    for m in ("iproj", "mproj", "crkr"):
        assert with_fd.records[0]["runs"][m]["distance"] == plain.records[0]["runs"][m]["distance"]
    fd = with_fd.records[0]["runs"]["fd"]
    assert with_fd.metrics["final_distance_fd"] == pytest.approx(fd["distance"][-1])
    assert fd["episodes"][-1] >= 3000
    assert fd["distance"][-1] < 0.5 * fd["distance"][0]
    task = make_task("cannon")
    tests = np.asarray(with_fd.records[0]["tests"])
    assert np.mean(miss_distance(task, tests, np.asarray(fd["final_params"]))) == \
        pytest.approx(fd["distance"][-1], rel=1e-12)
