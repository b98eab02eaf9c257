"""The ch. 10 balancing experiments at the smoke budget: metrics, curves, the MuJoCo check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.experiments import run_experiment
from ocskills.experiments.ch10_vip.balance4_random import BALANCE4_BOXES, balance4_templates
from ocskills.experiments.ch10_vip.balance_setup import (
    balance2_task,
    balance2_templates,
    rewards,
    template_policy,
)
from ocskills.tasks.balance4 import TABLE_8_6_LOWER, TABLE_8_6_UPPER, Balance4Push
from ocskills.tasks.push_batch import run_push_batch


def test_ch10_balance2_single_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch10-balance2-single", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    methods = ("vip_full", "vip_diag", "cmaes", "vip_diag_noisy", "cmaes_noisy")
    assert set(result.metrics) == {*(f"final_reward_{m}" for m in methods),
                                   "trial_time_vip_diag_s", "trial_time_vip_full_s",
                                   "mujoco_reward_gap"}
    rec = result.records[0]
    assert result.config.trial_config["push_point"] == "hip"  # the budget's reading (README)
    task, templates = balance2_task("hip"), balance2_templates()
    for method in methods:
        run = rec["runs"][method]
        assert run["episodes"] == [0, 30, 60]
        r = np.asarray(run["reward"])
        # a reward is -C <= 0 and above the worst case: falling at once with saturated torques
        assert np.all(r <= 0) and np.all(r > -2000.0 * 25 - 1e6)
        # the recorded final reward is that of the recorded final parameters at the test forces
        tests = (np.array([[25.0]]) if not method.endswith("noisy")
                 else np.linspace(22.5, 25.0, 2)[:, None])
        params = np.asarray(run["final_params"])
        assert np.mean(rewards(task, templates, params, tests, ("measured", "measured"))) == \
            pytest.approx(r[-1], rel=1e-12)
        key = rec["curve_keys"][method]
        assert result.metrics[f"final_reward_{method}"] == pytest.approx(run[key][-1])
        # the model and MuJoCo agree on the final policy (same URDF, both RK4: round-off)
        check = run["check"]
        assert check["mujoco_reward"] == pytest.approx(check["model_reward"], rel=1e-6)
    best = np.asarray(rec["runs"]["cmaes"]["best"])
    assert np.all(np.diff(best) >= 0)  # the largest reward so far never decreases
    assert float(result.metrics["trial_time_vip_diag_s"] or 0.0) > 0
    assert [p.name for p in result.figures] == ["ch10_balance2_single.png",
                                                "ch10_balance2_single_strategies.png",
                                                "ch10_velocity_profiles.png"]
    assert all(p.stat().st_size > 10_000 for p in result.figures)


def test_ch10_balance2_multi_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch10-balance2-multi", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    assert set(result.metrics) == {"final_reward_iproj", "final_reward_mproj",
                                   "final_reward_single", "trial_time_iproj_s",
                                   "mujoco_reward_gap"}
    rec = result.records[0]
    assert rec["forces"] == [12.5, 25.0]  # 2 forces evenly spaced up to 25 N s
    assert result.config.trial_config["push_point"] == "hip"  # the budget's reading (README)
    task, templates = balance2_task("hip"), balance2_templates()
    forces = np.asarray(rec["forces"])[:, None]
    for method in ("iproj", "mproj", "single"):
        run = rec["runs"][method]
        assert run["episodes"] == [0, 30, 60]
        assert result.metrics[f"final_reward_{method}"] == pytest.approx(run["reward"][-1])
        # the final value is the mean reward of the final parameters at the evaluation forces
        # (for "single": each learner's parameters at its own force)
        params = np.asarray(run["final_params"])
        assert np.mean(rewards(task, templates, params, forces, ("measured", "measured"))) == \
            pytest.approx(run["reward"][-1], rel=1e-12)
        assert [c["context"] for c in run["checks"]] == [[f] for f in rec["forces"]]
        for c in run["checks"]:
            assert c["mujoco_reward"] == pytest.approx(c["model_reward"], rel=1e-6)
    assert [p.name for p in result.figures] == ["ch10_balance2_multi.png",
                                                "ch10_balance2_multi_strategies.png"]


def test_ch10_balance4_random_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch10-balance4-random", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    assert set(result.metrics) == {"final_success_rate", "final_reward", "mujoco_reward_gap"}
    rec = result.records[0]
    pushes = np.asarray(rec["pushes"])
    # 3 push vectors of norm 25 N s
    assert pushes.shape == (3, 4)
    np.testing.assert_allclose(np.linalg.norm(pushes, axis=1), 25.0, rtol=1e-12)
    run = rec["runs"]["iproj"]
    assert run["episodes"] == [0, 50, 100]
    config = result.config.trial_config
    # the budget's readings (README): the narrow box, m1 from rest
    assert (config["template_box"], config["m1_start"]) == ("narrow", "rest")
    templates = balance4_templates("narrow")
    assert templates.k == 39
    task = Balance4Push(push_model="physical", noise_std=0.0)
    params = np.asarray(run["final_params"])
    out = run_push_batch(task, template_policy(task, templates, params, ("rest", "measured")),
                         pushes)
    assert run["reward"][-1] == pytest.approx(-np.mean(out.costs), rel=1e-12)
    assert run["success"][-1] == pytest.approx(np.mean(~out.fallen))
    assert result.metrics["final_success_rate"] == pytest.approx(run["success"][-1])
    for c in run["checks"]:
        assert c["mujoco_reward"] == pytest.approx(c["model_reward"], rel=1e-6)
    assert [p.name for p in result.figures] == ["ch10_balance4_random.png",
                                                "ch10_balance4_random_strategies.png"]


def test_balance4_boxes_keep_the_set_points_inside_table_8_6() -> None:
    # every template box plans set-points the robot may hold without counting as fallen, and
    # the narrow box lies inside the wide one (exact comparisons)
    for box in BALANCE4_BOXES.values():
        assert np.all(np.asarray(box["set_point_lower"]) >= TABLE_8_6_LOWER)
        assert np.all(np.asarray(box["set_point_upper"]) <= TABLE_8_6_UPPER)
    wide, narrow = balance4_templates("wide"), balance4_templates("narrow")
    assert np.all(narrow.lower >= wide.lower) and np.all(narrow.upper <= wide.upper)
