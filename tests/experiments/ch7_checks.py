"""Checks shared by the ch. 7 experiment tests (not a test module)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

from ocskills.experiments import run_experiment
from ocskills.experiments.framework.runner import RunResult


def smoke_curve_metrics(name: str, out_dir: Path, methods: Sequence[str]
                        ) -> tuple[RunResult, Mapping[str, float]]:
    """Run ``name`` at ``smoke`` and check every method's curve metrics.

    Each metric is finite, the best of the mean curve is at least its final value, and the
    same greedy decisions on the RK4 model and on the MuJoCo twin give returns within 2 %
    (RK4 against MuJoCo's integrator over the short smoke episodes).
    """
    result = run_experiment(name, budget="smoke", executor="serial", out_dir=out_dir,
                            progress=False)
    m = {key: value for key, value in result.metrics.items() if value is not None}
    for method in methods:
        for key in ("final_return_{}_mean", "final_return_{}_std", "best_return_{}",
                    "early_return_{}_mean", "mujoco_final_return_{}_mean"):
            assert np.isfinite(m[key.format(method)])
        assert m[f"best_return_{method}"] >= m[f"final_return_{method}_mean"]
        assert m[f"mujoco_final_return_{method}_mean"] == pytest.approx(
            m[f"final_return_{method}_mean"], rel=0.02)
    return result, m
