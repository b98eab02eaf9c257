"""control-validation (smoke): planners equal Riccati on LQ problems; plans hold in MuJoCo."""

from __future__ import annotations

from pathlib import Path

from ocskills.experiments import run_experiment


def test_control_validation_smoke(tmp_path: Path) -> None:
    result = run_experiment("control-validation", budget="smoke", executor="serial",
                            out_dir=tmp_path, progress=False)
    # a NaN metric is stored as None: leaving it out, a test on it fails as missing
    m = {key: value for key, value in result.metrics.items() if value is not None}
    # LQ problems: gains, trajectory and cost within 1e-6 relative of Riccati (issue 3)
    for planner in ("ilqg", "aico"):
        for what in ("gain", "affine", "trajectory", "cost"):
            assert m[f"lq_{planner}_{what}_err"] < 1e-6, (planner, what)
    assert m["torque_limit_violation"] == 0.0  # no execution commands beyond the limits
    for tag in ("pendulum-swingup_ilqg", "pendulum-swingup_aico", "balance4-push-F10_ilqg",
                "balance4-push-F10_aico"):
        assert m[f"{tag}_converged"] == 1.0, tag
        assert m[f"{tag}_fallen"] == 0.0, tag
        assert m[f"{tag}_final_state_err"] < 0.05, tag  # upright at rest: 0.05 rad, rad/s
        assert m[f"{tag}_cost_gap"] < 1e-9, tag  # the same map in MuJoCo: round-off
    assert m["swingup_mujoco_cost"] == m["pendulum-swingup_ilqg_mujoco_cost"]
    names = sorted(p.name for p in result.figures)
    assert names == ["control_validation_convergence.png", "control_validation_trajectories.png"]
