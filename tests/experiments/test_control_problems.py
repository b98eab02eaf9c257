"""Both planners swing up the 2-link pendulum and the plans hold in MuJoCo (issue 3)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.experiments.validation.control_problems import swingup_problem
from ocskills.experiments.validation.control_validation import plan_problem, validate


@pytest.mark.parametrize("planner", ["ilqg", "aico"])
def test_double_pendulum_swingup_in_mujoco(planner: str) -> None:
    problem = swingup_problem("double_pendulum", horizon=100)
    plan = plan_problem(problem, planner)
    assert plan.converged
    report = validate(problem, plan)
    assert report.mujoco is not None
    final = report.mujoco.states[-1]
    assert np.max(np.abs(final)) < 0.01  # upright at rest: 0.01 rad and rad/s
    assert report.applied_violation == 0.0 and report.commanded_violation == 0.0
    # the model and MuJoCo integrate the same map: the costs agree to round-off
    assert report.mujoco_cost == pytest.approx(report.model_cost, rel=1e-9)
    assert np.max(np.abs(report.mujoco.controls)) > 9.9  # the 10 Nm limit is used
