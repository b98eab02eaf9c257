"""TimeVaryingLinearPolicy: the law of every step, the steps past the horizon, bad arguments.

Written against the surviving mutants of ``make mutation`` on ``control/`` (``plan.py``,
``docs/mutation/control_ilqg_qp.md``).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.plan import TimeVaryingLinearPolicy
from ocskills.core.exceptions import ConfigError, ShapeError

T, NU, NX = 4, 2, 3


def _law() -> TimeVaryingLinearPolicy:
    rng = np.random.default_rng(7)
    return TimeVaryingLinearPolicy(rng.normal(size=(T, NU, NX)), rng.normal(size=(T, NU)),
                                   np.array([-np.inf, -0.5]), np.array([np.inf, 0.5]))


def test_each_step_and_the_steps_past_the_horizon() -> None:
    """``u_t = clip(k_t + K_t x)``; ``t >= T`` uses step ``T - 1`` (seed 7, 1e-15)."""
    law = _law()
    x = np.array([0.4, -1.0, 2.0])
    for t in range(T + 3):
        i = min(t, T - 1)
        want = np.clip(law.k[i] + law.K[i] @ x, [-np.inf, -0.5], [np.inf, 0.5])
        np.testing.assert_allclose(law.act(x, t), want, rtol=0.0, atol=1e-15)
    assert not np.allclose(law.act(x, T - 2), law.act(x, T - 1))  # the steps differ
    assert law.horizon == T


def test_bad_arguments_name_what_is_wrong() -> None:
    law = _law()
    with pytest.raises(ShapeError, match=r"^x must have shape \(3,\), got shape \(2,\)$"):
        law.act(np.zeros(2), 0)
    with pytest.raises(ConfigError, match=r"^time step must be >= 0, got -1$"):
        law.act(np.zeros(NX), -1)
    with pytest.raises(ShapeError, match=r"^k must have shape \(4, 2\), got shape \(4, 3\)$"):
        TimeVaryingLinearPolicy(law.K, np.zeros((T, 3)), law.u_low, law.u_high)
    # a 2-D gain is refused by name (it used to be reported as a wrong shape of k)
    flat = r"^K must have shape \(any, any, any\), got shape \(4, 2\)$"
    with pytest.raises(ShapeError, match=flat):
        TimeVaryingLinearPolicy(law.K[:, :, 0], np.zeros((T, NU)), law.u_low, law.u_high)
