"""LinearFeedback: the LQR law's closed-loop cost is x0^T S x0; reference offsets; clipping."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control import dlqr
from ocskills.control.policies import LinearFeedback
from ocskills.core.exceptions import ConfigError, ShapeError

#: Discrete double integrator, dt = 0.1 s.
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
Q, R = np.diag([1.0, 0.1]), np.array([[0.01]])


def test_lqr_law_cost_equals_riccati_value() -> None:
    """Rolling out ``from_lqr`` for 2000 steps sums to ``x0^T S x0`` (rel. 1e-10)."""
    res = dlqr(A, B, Q, R)
    x_ref = np.array([0.3, 0.0])  # an equilibrium of the double integrator (u = 0)
    law = LinearFeedback.from_lqr(res, x_ref)
    x0 = np.array([1.3, -0.5])  # error x0 - x_ref = [1.0, -0.5]
    x, total = x0.copy(), 0.0
    for t in range(2000):
        u = law.act(x, t)
        e = x - x_ref
        total += float(e @ Q @ e + u @ R @ u)
        x = A @ x + B @ u
    e0 = x0 - x_ref
    assert total == pytest.approx(float(e0 @ res.S @ e0), rel=1e-10)


def test_law_is_affine_and_clipped() -> None:
    """``u = u_ref + K (x - x_ref)`` exactly (round-off), then clipped to the bounds."""
    K = np.array([[2.0, -1.0], [0.5, 0.0]])
    law = LinearFeedback(K, np.array([1.0, 2.0]), np.array([0.1, -0.2]),
                         np.array([-1.0, -np.inf]), np.array([1.0, np.inf]))
    np.testing.assert_allclose(law.act(np.array([1.2, 2.1]), 0), [0.4, -0.1], atol=1e-15)
    np.testing.assert_allclose(law.act(np.array([10.0, 2.0]), 7), [1.0, 4.3], atol=1e-15)
    assert (law.n_u, law.n_x) == (2, 2)


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ShapeError, match="x_ref"):
        LinearFeedback(np.eye(2), np.zeros(3))
    with pytest.raises(ShapeError, match="u_ref"):
        LinearFeedback(np.eye(2), np.zeros(2), np.zeros(3))
    with pytest.raises(ConfigError, match="u_low must be <= u_high"):
        LinearFeedback(np.eye(2), np.zeros(2), u_low=np.ones(2), u_high=np.zeros(2))
    with pytest.raises(ShapeError, match="x"):
        LinearFeedback(np.eye(2), np.zeros(2)).act(np.zeros(3), 0)
