"""Quadratic models from weights (lq_model), evaluated (model_values), absolute terms."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ocskills.control.costs.lq_model import (
    absolute_terms,
    lq_model,
    model_values,
    nominal_or_zero,
)
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray


def _random_model(rng: np.random.Generator, T: int, n_x: int, n_u: int) -> QuadraticModel:
    def sym(*shape: int) -> FloatArray:
        M = rng.standard_normal(shape)
        return M + np.swapaxes(M, -1, -2)

    return QuadraticModel(rng.standard_normal(T + 1), rng.standard_normal((T + 1, n_x)),
                          rng.standard_normal((T, n_u)), sym(T + 1, n_x, n_x),
                          sym(T, n_u, n_u), rng.standard_normal((T, n_u, n_x)))


def _by_hand(m: QuadraticModel, X: FloatArray, U: FloatArray, Xn: FloatArray,
             Un: FloatArray) -> FloatArray:
    """The module docstring's l_t, one step at a time."""
    T = len(U)
    out = np.empty(T + 1)
    for t in range(T + 1):
        dx = X[t] - Xn[t]
        out[t] = m.value[t] + m.lx[t] @ dx + 0.5 * dx @ m.lxx[t] @ dx
        if t < T:
            du = U[t] - Un[t]
            out[t] += m.lu[t] @ du + 0.5 * du @ m.luu[t] @ du + du @ m.lux[t] @ dx
    return out


def test_lq_model_is_the_thesis_convention_by_hand() -> None:
    # l_t = x^T Q x + u^T R u + 2 u^T N x + q^T x + r^T u + e: lxx = 2 Q, luu = 2 R,
    # lux = 2 N, lx = q, lu = r, value = e (exact); single matrices repeat over the steps
    Q, R, N = np.array([[2.0, 0.5], [0.5, 1.0]]), np.array([[3.0]]), np.array([[0.25, -1.0]])
    m = lq_model(Q, R, 2, N=N, q=[1.0, -2.0], r=[0.5], const=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(m.lxx, [2 * Q] * 3)
    np.testing.assert_array_equal(m.luu, [2 * R] * 2)
    np.testing.assert_array_equal(m.lux, [2 * N] * 2)
    np.testing.assert_array_equal(m.lx, [[1.0, -2.0]] * 3)
    np.testing.assert_array_equal(m.lu, [[0.5]] * 2)
    np.testing.assert_array_equal(m.value, [1.0, 2.0, 3.0])
    # its value at (x, u) is the cost: step 0 at x = [1, 1], u = 2 by hand
    X, U = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]]), np.array([[2.0], [0.0]])
    v = model_values(m, X, U)
    assert v[0] == 4.0 + 12.0 + 2 * 2 * (-0.75) + (-1.0) + 1.0 + 1.0
    np.testing.assert_array_equal(v[1:], [2.0, 3.0])
    # defaults: zero cross weights, linear terms and constants, of the right shapes
    z = lq_model(Q, R, 2)
    assert z.lux.shape == (2, 1, 2) and z.lx.shape == (3, 2) and z.lu.shape == (2, 1)
    assert z.value.shape == (3,)
    for a in (z.lux, z.lx, z.lu, z.value):
        assert not a.any()
    # a scalar constant is repeated like the matrices
    np.testing.assert_array_equal(lq_model(Q, R, 2, const=5.0).value, [5.0] * 3)


def test_lq_model_per_step_weights_are_copied() -> None:
    rng = np.random.default_rng(3)
    T = 3
    Q, R = rng.standard_normal((T + 1, 2, 2)), rng.standard_normal((T, 1, 1))
    N, q = rng.standard_normal((T, 1, 2)), rng.standard_normal((T + 1, 2))
    r, e = rng.standard_normal((T, 1)), rng.standard_normal(T + 1)
    m = lq_model(Q, R, T, N=N, q=q, r=r, const=e)
    np.testing.assert_array_equal(m.lxx, 2 * Q)
    np.testing.assert_array_equal(m.lux, 2 * N)
    np.testing.assert_array_equal(m.lx, q)
    # the model owns its arrays: changing the inputs later does not change it
    lx, lu, value = q.copy(), r.copy(), e.copy()
    q += 1.0
    r += 1.0
    e += 1.0
    np.testing.assert_array_equal(m.lx, lx)
    np.testing.assert_array_equal(m.lu, lu)
    np.testing.assert_array_equal(m.value, value)
    # and may change them (no read-only broadcast views)
    b = lq_model(np.eye(2), np.eye(1), T, q=[1.0, 2.0], r=[1.0], const=1.0)
    b.lx[0, 0] = b.lu[0, 0] = b.value[0] = 7.0
    assert b.lx[1, 0] == 1.0 and b.lu[1, 0] == 1.0 and b.value[1] == 1.0


def test_lq_model_arguments_in_full() -> None:
    Q, R = np.eye(2), np.eye(1)
    for bad in (0, -1, True, 1.5, "3"):
        with pytest.raises(ConfigError, match=rf"^horizon must be a positive integer, got "
                                              rf"{bad!r}$"):
            lq_model(Q, R, bad)  # type: ignore[arg-type]
    for T in (1, np.int64(1)):
        assert lq_model(Q, R, T).lu.shape == (1, 1)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^Q must have shape \(any, any\), got shape \(2,\)$"):
        lq_model(np.ones(2), R, 3)
    # the shape of R, not of Q, in R's message (fixed defect: it named Q's shape)
    with pytest.raises(ShapeError, match=r"^R must have shape \(any, any\), got shape "
                                         r"\(1, 1, 1, 1\)$"):
        lq_model(Q, np.ones((1, 1, 1, 1)), 3)
    with pytest.raises(ShapeError, match=r"^R must have shape \(any, any\), got shape \(1,\)$"):
        lq_model(Q, np.ones(1), 3)
    # the dimensions are read off the last axis of Q and R
    cases: list[tuple[dict[str, Any], str]] = [
        ({"Q": np.ones((2, 3))}, r"^Q must have shape \(3, 3\), got shape \(2, 3\)$"),
        ({"Q": np.ones((4, 2, 3))}, r"^Q must have shape \(4, 3, 3\), got shape \(4, 2, 3\)$"),
        ({"R": np.ones((2, 1))}, r"^R must have shape \(1, 1\), got shape \(2, 1\)$"),
        ({"R": np.ones((3, 2, 1))}, r"^R must have shape \(3, 1, 1\), got shape \(3, 2, 1\)$"),
        ({"Q": np.ones((3, 2, 2))}, r"^Q must have shape \(4, 2, 2\), got shape \(3, 2, 2\)$"),
        ({"R": np.ones((4, 1, 1))}, r"^R must have shape \(3, 1, 1\), got shape \(4, 1, 1\)$"),
        ({"N": np.ones((2, 1))}, r"^N must have shape \(1, 2\), got shape \(2, 1\)$"),
        ({"N": np.ones((4, 1, 2))}, r"^N must have shape \(3, 1, 2\), got shape \(4, 1, 2\)$"),
        ({"q": np.ones(3)}, r"^q must have shape \(2,\), got shape \(3,\)$"),
        ({"q": np.ones((3, 2))}, r"^q must have shape \(4, 2\), got shape \(3, 2\)$"),
        ({"r": np.ones(2)}, r"^r must have shape \(1,\), got shape \(2,\)$"),
        ({"r": np.ones((4, 1))}, r"^r must have shape \(3, 1\), got shape \(4, 1\)$"),
        ({"const": np.ones(3)}, r"^const must have shape \(4,\), got shape \(3,\)$"),
    ]
    for kwargs, message in cases:
        args: dict[str, Any] = {"Q": Q, "R": R, "horizon": 3} | kwargs
        with pytest.raises(ShapeError, match=message):
            lq_model(**args)


def test_model_values_and_absolute_terms_against_the_step_by_step_sums() -> None:
    # model_values is the docstring's l_t at (X, U) around (X_nom, U_nom); absolute_terms
    # rewrites it as g0 + gx^T x + gu^T u + 1/2 x^T lxx x + 1/2 u^T luu u + u^T lux x
    # (seed 4; 1e-12 relative, round-off of sums over 3 + 2 coordinates)
    rng = np.random.default_rng(4)
    T, n_x, n_u = 4, 3, 2
    m = _random_model(rng, T, n_x, n_u)
    X, U = rng.standard_normal((T + 1, n_x)), rng.standard_normal((T, n_u))
    Xn, Un = rng.standard_normal((T + 1, n_x)), rng.standard_normal((T, n_u))
    np.testing.assert_allclose(model_values(m, X, U, Xn, Un), _by_hand(m, X, U, Xn, Un),
                               rtol=1e-12, atol=1e-12)
    zero_x, zero_u = np.zeros((T + 1, n_x)), np.zeros((T, n_u))
    np.testing.assert_allclose(model_values(m, X, U), _by_hand(m, X, U, zero_x, zero_u),
                               rtol=1e-12, atol=1e-12)
    gx, gu, g0 = absolute_terms(m, Xn, Un)
    assert gx.shape == (T + 1, n_x) and gu.shape == (T, n_u) and g0.shape == (T + 1,)
    absolute = _by_hand(QuadraticModel(g0, gx, gu, m.lxx, m.luu, m.lux), X, U, zero_x, zero_u)
    np.testing.assert_allclose(absolute, _by_hand(m, X, U, Xn, Un), rtol=1e-12, atol=1e-12)
    # the expansion itself is not changed
    np.testing.assert_array_equal(model_values(m, Xn, Un, Xn, Un), m.value)


def test_model_values_of_a_quadratic_cost_is_the_cost() -> None:
    # a quadratic cost's model at any point reproduces the cost everywhere (1e-12 relative)
    rng = np.random.default_rng(5)
    T = 3
    L = rng.standard_normal((T + 1, 2, 2))
    cost = QuadraticCost(L @ np.swapaxes(L, 1, 2), np.full((T, 1, 1), 0.5), T,
                         x_ref=rng.standard_normal((T + 1, 2)), u_ref=rng.standard_normal((T, 1)))
    Xn, Un = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    X, U = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    np.testing.assert_allclose(model_values(cost.quadratize(Xn, Un), X, U, Xn, Un),
                               cost.values(X, U), rtol=1e-12)


def test_model_values_shapes_in_full() -> None:
    m = lq_model(np.eye(2), np.eye(1), 3)
    X, U = np.zeros((4, 2)), np.zeros((3, 1))
    cases = [
        ((np.zeros((3, 2)), U, None, None), r"^X must have shape \(4, 2\), got shape \(3, 2\)$"),
        ((X, np.zeros((3, 2)), None, None), r"^U must have shape \(3, 1\), got shape \(3, 2\)$"),
        ((X, U, np.zeros((4, 3)), None), r"^X_nom must have shape \(4, 2\), got shape \(4, 3\)$"),
        ((X, U, None, np.zeros((4, 1))), r"^U_nom must have shape \(3, 1\), got shape \(4, 1\)$"),
    ]
    for args, message in cases:
        with pytest.raises(ShapeError, match=message):
            model_values(m, *args)
    np.testing.assert_array_equal(nominal_or_zero("X", None, (2, 3)), np.zeros((2, 3)))
    with pytest.raises(ShapeError, match=r"^X must have shape \(2, 3\), got shape \(3, 2\)$"):
        nominal_or_zero("X", np.zeros((3, 2)), (2, 3))
