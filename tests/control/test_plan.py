"""TimeVaryingLinearPolicy: the law of every step, the steps past the horizon, bad arguments.

Written against the surviving mutants of ``make mutation`` on ``control/`` (``plan.py``,
``docs/mutation/control_ilqg_qp.md``).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.plan import Plan, TimeVaryingLinearPolicy, affine_terms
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


def _plan_arrays(T_: int = 4, n_u: int = 2, n_x: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(11)
    return {"x": rng.normal(size=(T_ + 1, n_x)), "u": rng.normal(size=(T_, n_u)),
            "K": rng.normal(size=(T_, n_u, n_x)), "k": rng.normal(size=(T_, n_u))}


def _plan(**arrays: np.ndarray) -> Plan:
    return Plan(cost=1.0, cost_history=(2.0, 1.0), converged=True, iterations=1,
                u_low=np.full(NU, -np.inf), u_high=np.full(NU, np.inf), **arrays)


def test_plan_shapes_are_checked_against_the_controls() -> None:
    """T and n_u from ``u``, n_x from ``x``; each wrong array named with its expected shape."""
    good = _plan_arrays()
    plan = _plan(**good)
    assert plan.horizon == T
    with pytest.raises(ShapeError,
                       match=r"^plan states must have shape \(5, 3\), got shape \(4, 3\)$"):
        _plan(**{**good, "x": good["x"][:-1]})
    with pytest.raises(ShapeError,
                       match=r"^plan gains K must have shape \(4, 2, 3\), got shape \(4, 3, 3\)$"):
        _plan(**{**good, "K": np.zeros((T, 3, NX))})
    with pytest.raises(ShapeError,
                       match=r"^plan gains K must have shape \(4, 2, 3\), got shape \(4, 2, 2\)$"):
        _plan(**{**good, "K": np.zeros((T, NU, 2))})
    with pytest.raises(ShapeError,
                       match=r"^plan affine terms k must have shape \(4, 2\), got shape \(5, 2\)$"):
        _plan(**{**good, "k": np.zeros((T + 1, NU))})
    # n_x comes from x (not from u): a plan with n_x = 1 and n_u = 2 is accepted
    one = _plan_arrays(n_x=1)
    assert _plan(**one).K.shape == (T, NU, 1)


def test_affine_terms_in_closed_form() -> None:
    """``k_t = u_t - K_t x_t`` for ``t < T``; the last state is not used (seed 11, 1e-14)."""
    a = _plan_arrays()
    got = affine_terms(a["K"], a["x"], a["u"])
    want = np.array([a["u"][t] - a["K"][t] @ a["x"][t] for t in range(T)])
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-14)
    # the law it defines reproduces the nominal controls on the nominal states
    for t in range(T):
        np.testing.assert_allclose(got[t] + a["K"][t] @ a["x"][t], a["u"][t], rtol=0.0,
                                   atol=1e-14)
