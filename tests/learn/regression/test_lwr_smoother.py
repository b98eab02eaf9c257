"""The fixed-design LWR smoother equals the LWR prediction for any targets."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.learn.regression.lwr import build_index, lwr_predict_on, neighbour_weights
from ocskills.learn.regression.lwr_smoother import build_smoother, smooth


@pytest.mark.parametrize("weighted", [False, True])
def test_smoother_matches_lwr_for_new_targets(weighted: bool) -> None:
    rng = np.random.default_rng(7)
    z = rng.uniform(-1, 1, (400, 3))
    q = rng.uniform(-1.2, 1.2, (60, 3))
    u = rng.uniform(0.2, 3.0, 400) if weighted else None
    h = np.array([0.3, 0.4, 0.5])
    index = build_index(z, np.zeros((400, 1)), h, u)
    idx, w = neighbour_weights(index, q / h, k=40)
    sm = build_smoother(index, z, q, idx, w, 1e-3)
    for seed in range(3):  # the same smoother serves every target vector
        y = np.random.default_rng(seed).standard_normal(400)
        ref_index = build_index(z, y[:, None], h, u)
        ref = lwr_predict_on(ref_index, q, idx, w, 1e-3).value[:, 0]
        # two orders of the same linear algebra: round-off of O(1) predictions
        np.testing.assert_allclose(smooth(sm, y), ref, rtol=0, atol=1e-10)
