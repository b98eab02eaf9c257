"""``ch3-reward-prediction`` at the smoke budget: both learners reach the graph's optimum."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.experiments import run_experiment
from ocskills.experiments.ch03_graphs.reward_prediction import (
    EXPERIMENT_BUDGETS,
    agent_config,
    sample_nodes,
)
from ocskills.tasks import make_task


def test_ch3_reward_prediction_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch3-reward-prediction", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    m = {k: v for k, v in result.metrics.items() if v is not None}  # every metric has a value
    assert set(m) == {"edges_visited_fraction_with", "edges_visited_fraction_without",
                      "return_with", "return_without"}
    rec = result.records[0]
    for name in ("with", "without"):
        run = rec[name]
        # both reach the optimum within the 1 % tolerance of the budget at smoke
        assert run["optimal_episode"] is not None
        assert m[f"return_{name}"] >= run["optimum"] * 1.01
        assert 0.0 < m[f"edges_visited_fraction_{name}"] <= 1.0
        # the visited fraction never falls
        assert np.all(np.diff(run["fractions"]) >= 0)
    assert rec["with"]["optimum"] == rec["without"]["optimum"]  # the same nodes
    # Fig. 3.3 at smoke (150 nodes, the budget's seed): prediction reaches the optimum after
    # visiting fewer edges (0.09 against 0.20 when written; the thesis: about half)
    assert m["edges_visited_fraction_with"] < 0.75 * m["edges_visited_fraction_without"]
    assert [p.name for p in result.figures] == ["ch3_reward_prediction.png"]
    assert result.figures[0].stat().st_size > 10_000


def test_nodes_are_uniform_outside_the_goal_disc() -> None:
    task = make_task("puddle-static")
    x = sample_nodes(task, 2000, np.random.default_rng(3))
    assert x.shape == (2000, 2)
    assert np.all(np.linalg.norm(x - np.asarray(task.goal), axis=1) > task.goal_radius)
    # uniform on the square: mean 0.5 per axis within 4 standard errors (0.29 / sqrt(2000))
    assert np.all(np.abs(x.mean(axis=0) - 0.5) < 4 * 0.29 / np.sqrt(2000))


def test_budget_sets_the_prediction_parameters() -> None:
    # the readings of Sec. 3.4 are budget keys: eps_s = eps_t, the angle, beta and w_0
    budget = {**EXPERIMENT_BUDGETS["default"], "prediction_radius": 0.04, "max_angle_deg": 30.0,
              "beta": 1.5, "initial_weight": 0.2}
    cfg = agent_config(budget, prediction=True)
    p = cfg.prediction
    assert (p.start_radius, p.target_radius, p.beta, p.initial_weight) == (0.04, 0.04, 1.5, 0.2)
    assert p.max_angle == pytest.approx(np.pi / 6, abs=1e-15)
    assert cfg.use_prediction and not agent_config(budget, prediction=False).use_prediction
    assert cfg.connect_radius == budget["connect_radius"] and cfg.epsilon == budget["epsilon"]
