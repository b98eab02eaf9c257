"""LinearFeedback: the LQR law's closed-loop cost is x0^T S x0; reference offsets; clipping."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control import dlqr
from ocskills.control.policies import LinearFeedback
from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError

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


def test_from_lqr_passes_reference_and_bounds() -> None:
    """``from_lqr``: ``K = -K_lqr`` and the given ``u_ref``, bounds; defaults 0, -inf, inf."""
    res = dlqr(A, B, Q, R)
    law = LinearFeedback.from_lqr(res, [0.3, 0.0], u_ref=[0.2], u_low=[-0.5], u_high=[0.4])
    np.testing.assert_array_equal(law.K, -res.K)
    np.testing.assert_array_equal(law.u_ref, [0.2])
    np.testing.assert_array_equal(law.u_low, [-0.5])
    np.testing.assert_array_equal(law.u_high, [0.4])
    assert law.x_ref.dtype == np.float64 and law.u_ref.dtype == np.float64
    x = np.array([0.31, 0.0])  # near x_ref: unclipped, u = 0.2 - K_lqr (x - x_ref) (1e-15)
    np.testing.assert_allclose(law.act(x, 0), 0.2 - res.K @ (x - [0.3, 0.0]), rtol=0,
                               atol=1e-15)
    assert law.act(np.array([-10.0, 0.0]), 0)[0] == 0.4  # clipped above
    assert law.act(np.array([10.0, 0.0]), 0)[0] == -0.5  # clipped below
    plain = LinearFeedback.from_lqr(res, [1, 0])  # integer reference converted
    np.testing.assert_array_equal(plain.u_ref, [0.0])
    np.testing.assert_array_equal(plain.u_low, [-np.inf])
    np.testing.assert_array_equal(plain.u_high, [np.inf])
    assert plain.x_ref.dtype == np.float64


def test_defaults_and_bounds_at_their_boundaries() -> None:
    """Defaults u_ref = 0, no clipping; equal bounds fix the control; messages in full."""
    K = np.array([[1.0, 2.0]])
    law = LinearFeedback(K, np.array([1.0, 1.0]))
    np.testing.assert_array_equal(law.u_ref, [0.0])
    np.testing.assert_array_equal(law.u_low, [-np.inf])
    np.testing.assert_array_equal(law.u_high, [np.inf])
    assert law.act(np.array([1e200, 1.0]), 0)[0] == 1e200  # no clipping by default
    assert law.act(np.array([-1e200, 1.0]), 0)[0] == -1e200
    fixed = LinearFeedback(K, np.zeros(2), u_low=np.array([0.5]), u_high=np.array([0.5]))
    assert fixed.act(np.array([3.0, -4.0]), 0)[0] == 0.5  # u_low = u_high is allowed
    with pytest.raises(ShapeError, match=r"^K must have shape \(any, any\), got shape \(2,\)$"):
        LinearFeedback(np.ones(2), np.zeros(2))
    with pytest.raises(ShapeError, match=r"^x_ref must have shape \(2,\), got shape \(3,\)$"):
        LinearFeedback(K, np.zeros(3))
    with pytest.raises(NonFiniteError, match=r"^x_ref must be finite"):
        LinearFeedback(K, np.array([np.nan, 0.0]))
    for name in ("u_ref", "u_low", "u_high"):
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(1,\), got shape "
                                             rf"\(2,\)$"):
            LinearFeedback(K, np.zeros(2), **{name: np.zeros(2)})
    for name in ("u_low", "u_high"):
        with pytest.raises(ConfigError, match=r"^u_low and u_high must not be NaN \(use -inf / "
                                              r"inf for no bound\)$"):
            LinearFeedback(K, np.zeros(2), **{name: np.array([np.nan])})
    with pytest.raises(ConfigError, match=r"^u_low must be <= u_high, got \[1\. 1\.\] and "
                                          r"\[0\. 2\.\]$"):
        LinearFeedback(np.eye(2), np.zeros(2), u_low=np.ones(2), u_high=np.array([0.0, 2.0]))
    with pytest.raises(ShapeError, match=r"^x must have shape \(2,\), got shape \(3,\)$"):
        law.act(np.zeros(3), 0)


def test_arguments_are_converted_to_float_arrays() -> None:
    """Lists and integer arrays become float64 arrays of the law (K, x_ref, u_ref, bounds)."""
    law = LinearFeedback([[1, 2]], [1, 0], [0], [-1], [1])  # type: ignore[arg-type]
    for name in ("K", "x_ref", "u_ref", "u_low", "u_high"):
        value = getattr(law, name)
        assert isinstance(value, np.ndarray) and value.dtype == np.float64, name
    assert law.act(np.array([1.25, 0.0]), 0)[0] == 0.25
