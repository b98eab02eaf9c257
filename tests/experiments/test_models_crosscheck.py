"""models-crosscheck at the smoke budget: CasADi, Pinocchio and MuJoCo agree to 1e-9."""

from __future__ import annotations

from pathlib import Path

from ocskills.experiments import read_results, run_experiment

QUANTITIES = ("mass_matrix", "bias", "forward_dynamics", "com", "com_jacobian", "step")
TREE_QUANTITIES = ("mass_matrix", "com", "com_jacobian", "frame_pose")


def test_models_crosscheck_smoke(tmp_path: Path) -> None:
    result = run_experiment("models-crosscheck", budget="smoke", seed=3, executor="serial",
                            out_dir=tmp_path, progress=False)
    # a NaN metric is stored as None: leaving it out, a test on it fails as missing
    m = {key: value for key, value in result.metrics.items() if value is not None}
    for key in QUANTITIES:
        # tolerance 1e-9 absolute (issue 2); values are typically 1e-16 .. 1e-11
        assert 0.0 <= m[f"{key}_err"] < 1e-9, key
    for key in TREE_QUANTITIES:
        # Pinocchio (free-flyer) vs MuJoCo (free joint) on the floating-base trees: 1e-9 absolute
        assert 0.0 <= m[f"tree_{key}_err"] < 1e-9, key
        # the HOAP-2-like humanoid under its own names (same tolerance)
        assert 0.0 <= m[f"hoap2_{key}_err"] < 1e-9, key
    for prefix in ("tree", "hoap2"):
        assert m[f"{prefix}_max_err"] == max(m[f"{prefix}_{key}_err"] for key in TREE_QUANTITIES)
    assert m["trees"] == 1.0  # the test trees behind tree_*
    assert m["max_err"] == max(m[f"{key}_err"] for key in QUANTITIES)
    saved = read_results(result.results_path)
    assert saved["metrics"]["max_err"] == result.metrics["max_err"]
    assert (tmp_path / "models-crosscheck" / "models_crosscheck.png").is_file()
    # trial 0 nominal, trial 1 random parameters: both compared for every robot
    assert [r["nominal"] for r in result.records] == [True, False]
    assert len(result.records[1]["per_robot"]) == 6
    assert list(result.records[1]["per_tree"]) == ["small_biped", "hoap2"]
