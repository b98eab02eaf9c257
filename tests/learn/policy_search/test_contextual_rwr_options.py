"""RWR's constructor (ch. 9.4, Peters & Schaal's reward-weighted regression): every option
reaching the policy and every refusal in full (written for the session-10 mutation run)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.learn.policy_search import RWR, BoxSpace, LinearGaussianPolicy

SPACE = BoxSpace([-5.0, 0.0], [5.0, 2.0])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"exploration_rate": 0.0}, r"^exploration_rate must be > 0, got 0\.0$"),
    ({"exploration_rate": [0.1, np.nan]}, r"^exploration_rate must be > 0, got \[0\.1, nan\]$"),
    ({"exploration_rate": [0.1, -0.1]}, r"^exploration_rate must be > 0, got \[0\.1, -0\.1\]$"),
    ({"popsize": 3}, r"^popsize must be an integer >= context_dim \+ 2 = 4, got 3$"),
    ({"popsize": 4.5}, r"^popsize must be an integer >= context_dim \+ 2 = 4, got 4\.5$"),
    ({"popsize": True}, r"^popsize must be an integer >= context_dim \+ 2 = 4, got True$"),
    ({"beta": 0.0}, r"^beta must be > 0, got 0\.0$"),
    ({"beta": np.inf}, r"^beta must be > 0, got inf$"),
    ({"min_exploration": -1.0}, r"^min_exploration must be >= 0, got -1\.0$"),
    ({"min_exploration": np.nan}, r"^min_exploration must be >= 0, got nan$"),
    ({"ridge": -1.0}, r"^ridge must be >= 0, got -1\.0$"),
    ({"ridge": np.inf}, r"^ridge must be >= 0, got inf$"),
    ({"n_history": 1}, r"^n_history must be an integer >= 2 \(the regression of step 2 needs 2 "
                       r"samples\) or None, got 1$"),
])
def test_rwr_refuses(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        RWR(SPACE, 2, **kwargs)


def test_rwr_mean_is_checked_against_the_box_under_its_name() -> None:
    with pytest.raises(BoundsError, match=r"^mean\[0\] = 9 lies outside its range \[-5, 5\]$"):
        RWR(SPACE, 2, [9.0, 1.0])
    with pytest.raises(ShapeError, match=r"^mean must have shape \(2,\), got shape \(3,\)$"):
        RWR(SPACE, 2, [0.0, 1.0, 0.0])


def test_rwr_options_reach_the_initial_policy() -> None:
    # A = [m0, 0, 0] per parameter and Sigma_0 = diag((rate * width)^2) (widths 10 and 2;
    # exact up to the round-off of the squares, 1e-15); small legal values are kept
    rwr = RWR(SPACE, 2, [1.0, 0.5], exploration_rate=[0.2, 0.05], popsize=4, beta=0.5,
              min_exploration=0.0, ridge=0.0)
    pol = rwr.policy
    assert isinstance(pol, LinearGaussianPolicy)
    np.testing.assert_array_equal(pol.gain, [[1.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    np.testing.assert_allclose(pol.covariance, np.diag([2.0**2, 0.1**2]), rtol=1e-15)
    assert (rwr.popsize, rwr.beta, rwr.min_exploration, rwr.ridge) == (4, 0.5, 0.0, 0.0)
    assert type(rwr.popsize) is int


def test_rwr_seed_reaches_the_exploration() -> None:
    # the same seed, the same draws; another seed, others
    s = np.zeros((4, 2))
    a, b = (RWR(SPACE, 2, popsize=4, seed=5).ask(s) for _ in range(2))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, RWR(SPACE, 2, popsize=4, seed=6).ask(s))
