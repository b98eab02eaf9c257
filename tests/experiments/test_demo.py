"""The demo: LQR, plain AICO and a PMP learned with CMA-ES on the 18 Ns shoulder push."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment
from ocskills.experiments.ch08_pmp.balance4.policies import make_balance_task
from ocskills.experiments.demo.baselines import lqr_policy, plain_aico_policy
from ocskills.experiments.demo.experiment import CONTROLLERS
from ocskills.tasks import rollout


def test_demo_smoke_metrics_and_backends_agree(tmp_path: Path) -> None:
    result = run_experiment("demo", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    # a NaN metric is stored as None: leaving it out, a test on it fails as missing
    m = {key: value for key, value in result.metrics.items() if value is not None}
    for name in CONTROLLERS:
        for key in ("cost_model", "cost_mujoco", "cost_gap", "success_rate"):
            assert np.isfinite(m[f"{name}_{key}"]), f"{name}_{key}"
        # same RK4 step and the same noise draws on both backends: the mean costs agree to
        # round-off (seen: <= 2.3e-14 relative, also for the episodes that fall)
        assert m[f"{name}_cost_mujoco"] == pytest.approx(m[f"{name}_cost_model"], rel=1e-10)
    assert m["max_cost_gap"] == max(m[f"{c}_cost_gap"] for c in CONTROLLERS)
    assert m["mujoco_agrees"] == 1.0
    # plain AICO does not converge on the 18 Ns push and its plan falls within 0.5 s (0.35 s)
    assert m["aico_converged"] == 0.0 and m["aico_success_rate"] == 0.0
    assert m["pmp_planned"] == 1.0
    assert m["pmp_episodes"] == 8.0  # 2 CMA-ES iterations x 4 candidates x 1 roll-out
    names = [p.name for p in result.figures]
    assert names[:2] == ["demo_push_response.png", "demo_learning_curve.png"]
    assert set(names[2:]) <= {"demo_filmstrip.png"}
    assert (tmp_path / "demo" / "demo_push_response.png").stat().st_size > 10_000


@pytest.mark.parametrize(("key", "value", "match"), [
    ("push", -1.0, "push must be a positive number <= 100"),
    ("duration", 0.2, "too short for a first phase"),
    ("plan_dt", 0.015, "multiple of dt"),
    ("filmstrip_times", [], r"filmstrip_times must be a list of 1\.\.50 items"),
    ("filmstrip_times", [0.0, 9.0], r"lie in \[0, duration"),
    ("eval_rollouts", 0, r"eval_rollouts must be an integer in \[1, 1000\]"),
    ("push_model", "physical", "push model"),
])
def test_demo_refuses_bad_budget_values(tmp_path: Path, key: str, value: object,
                                        match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        run_experiment("demo", budget="smoke", executor="serial", out_dir=tmp_path,
                       progress=False, overrides={key: value})
    assert not (tmp_path / "demo").exists()


def test_baselines_balance_a_small_push() -> None:
    """At 5 Ns (noise-free, 1 s) LQR and plain AICO keep the robot up; AICO converges."""
    task = make_balance_task({"push": 5.0, "push_model": "shoulder", "duration": 1.0})
    lqr = lqr_policy(task)
    x_ref = task.reference_state
    # the LQR law is u = -K (x - x_ref): zero torque at upright, clipped to the torque limits
    np.testing.assert_allclose(lqr.act(x_ref, 0), np.zeros(4), atol=1e-12)
    assert np.all(np.abs(lqr.act(x_ref + 10.0, 0)) <= task.control_bounds[1])
    plain = plain_aico_policy(task, 0.02, 100)
    assert plain.converged and plain.error == ""
    for policy in (lqr, plain.policy):
        run = rollout(task, policy, 0, noise=False)
        assert not run.trajectory.terminated
        assert np.max(np.abs(run.trajectory.states[-1, :4])) < 0.05  # back near upright [rad]
