"""Local forgetting and the Gaussian policy."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Policy
from ocskills.learn.value import GaussianPolicy
from ocskills.learn.value.forgetting import keep_mask


def test_forgetting_removes_old_samples_of_dense_regions_only() -> None:
    dense = np.zeros((20, 2))  # 20 copies of one point, oldest first
    lonely = np.array([[10.0, 10.0], [-10.0, 5.0]])
    keep = keep_mask(np.vstack([dense, lonely]), max_newer=5, radius=0.5)
    # sample i of the cluster has 19 - i newer copies: removed while 19 - i >= 5
    np.testing.assert_array_equal(keep, [False] * 15 + [True] * 5 + [True, True])
    with pytest.raises(ConfigError,
                       match=r"forgetting needs max_newer >= 1 and radius > 0, got 0, 0\.5"):
        keep_mask(dense, max_newer=0, radius=0.5)


def test_gaussian_policy_greedy_and_exploring() -> None:
    pol = GaussianPolicy(
        mean=lambda s: 0.5 * s[:, :1], std=lambda s: np.full((s.shape[0], 1), 0.1),
        observe=lambda x: x, lower=np.array([-1.0]), upper=np.array([1.0]),
        rng=np.random.default_rng(0),
    )
    assert isinstance(pol, Policy)
    np.testing.assert_allclose(pol.greedy().act(np.array([0.4, 3.0]), 0), [0.2], rtol=1e-15)
    np.testing.assert_allclose(pol.greedy().act(np.array([4.0, 0.0]), 0), [1.0])  # clipped
    draws = pol.act_batch(np.zeros((4000, 2)))[:, 0]
    # 4000 draws of N(0, 0.1^2): the sample std within 5 % (about 4.5 standard errors)
    assert abs(np.std(draws) - 0.1) < 0.005 and abs(np.mean(draws)) < 0.01
