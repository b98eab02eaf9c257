"""Quadratic and limit costs: values by hand, exact derivatives, boundaries and messages.

Written against the survivors of the mutation run of ``control/costs/`` (see
``docs/mutation/symbolic_costs_dynamics.md``): each test pins a formula, a boundary or a
message that no other test looked at.
"""

from __future__ import annotations

import numpy as np
import pytest
from exact_message import full

from ocskills.control.costs.limit_costs import (
    JointLimitCost,
    TorqueLimitCost,
    box_limit_model,
    box_penalty,
)
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.sum_cost import SumCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.types import FloatArray


def _spd(rng: np.random.Generator, n: int, shift: float = 0.1) -> FloatArray:
    a = rng.standard_normal((n, n))
    return a @ a.T + shift * np.eye(n)


# --------------------------------------------------------------------------------------------
# QuadraticCost


def test_quadratic_cost_values_and_derivatives_by_hand() -> None:
    """Per-step sums of (x - x_ref)^T Q_t (x - x_ref) + (u - u_ref)^T R_t (u - u_ref).

    Seed 0, time-varying weights and references; tolerance 1e-12 relative (the same sums).
    """
    rng = np.random.default_rng(0)
    T, n_x, n_u = 4, 3, 2
    Q = np.stack([_spd(rng, n_x) for _ in range(T + 1)])
    R = np.stack([_spd(rng, n_u) for _ in range(T)])
    xr, ur = rng.standard_normal((T + 1, n_x)), rng.standard_normal((T, n_u))
    X, U = rng.standard_normal((T + 1, n_x)), rng.standard_normal((T, n_u))
    cost = QuadraticCost(Q, R, T, x_ref=xr, u_ref=ur)
    expected = np.array([(X[t] - xr[t]) @ Q[t] @ (X[t] - xr[t]) for t in range(T + 1)])
    expected[:T] += [(U[t] - ur[t]) @ R[t] @ (U[t] - ur[t]) for t in range(T)]
    np.testing.assert_allclose(cost.values(X, U), expected, rtol=1e-12)
    m = cost.quadratize(X, U)
    np.testing.assert_allclose(m.value, expected, rtol=1e-12)
    np.testing.assert_allclose(m.lx, [2 * Q[t] @ (X[t] - xr[t]) for t in range(T + 1)],
                               rtol=1e-12)
    np.testing.assert_allclose(m.lu, [2 * R[t] @ (U[t] - ur[t]) for t in range(T)], rtol=1e-12)
    np.testing.assert_array_equal(m.lxx, 2 * Q)
    np.testing.assert_array_equal(m.luu, 2 * R)
    assert m.lux.shape == (T, n_u, n_x)
    np.testing.assert_array_equal(m.lux, 0.0)
    # the references are copies: changing the caller's arrays changes nothing
    xr[:] = 0.0
    ur[:] = 0.0
    np.testing.assert_allclose(cost.values(X, U), expected, rtol=1e-12)


def test_quadratic_cost_single_matrices_final_weight_and_vector_references() -> None:
    """One Q, R for all steps, Q_final for step T, x_ref/u_ref as vectors; exact sums."""
    Q, R, Qf = np.diag([1.0, 2.0]), np.array([[3.0]]), np.diag([5.0, 7.0])
    cost = QuadraticCost(Q, R, 2, x_ref=[1.0, -1.0], u_ref=[0.5], Q_final=Qf)
    X = np.array([[1.0, -1.0], [2.0, -1.0], [1.0, 0.0]])
    U = np.array([[0.5], [1.5]])
    # step 0 at the references, step 1: 1 * 1^2 + 3 * 1^2, final: 7 * 1^2
    np.testing.assert_array_equal(cost.values(X, U), [0.0, 4.0, 7.0])
    np.testing.assert_array_equal(cost.Q[:2], [Q, Q])
    np.testing.assert_array_equal(cost.Q[2], Qf)
    assert cost.n_x == 2 and cost.n_u == 1 and cost.horizon == 2
    # default references are zero
    zero = QuadraticCost(Q, R, 2)
    np.testing.assert_array_equal(zero.values(X, U), [1.0 + 2.0 + 0.75, 4.0 + 2.0 + 6.75, 1.0])
    np.testing.assert_array_equal(zero.x_ref, 0.0)
    np.testing.assert_array_equal(zero.u_ref, 0.0)


def test_quadratic_cost_weight_checks_at_their_boundaries() -> None:
    """PSD test on Q to -1e-12 times max(1, |eig|), PD test on R strict; symmetry to 1e-10."""
    T = 2
    R = np.array([[1.0]])
    QuadraticCost(np.zeros((2, 2)), R, T)  # eigenvalue 0 allowed for Q
    QuadraticCost(np.diag([1.0, -0.9e-12]), R, T)  # within -1e-12 * max(1, 1)
    QuadraticCost(np.diag([1e6, -0.9e-6]), R, T)  # relative to the largest eigenvalue 1e6
    QuadraticCost(np.diag([1.0, -1e-12]), R, T)  # the boundary itself is accepted
    # the scale is per step: a large Q_0 does not excuse Q_1's eigenvalue -1e-9
    with pytest.raises(ConfigError, match=r"^Q\[1\] must be positive semi-definite"):
        QuadraticCost(np.stack([np.diag([1e6, 1.0]), np.diag([1.0, -1e-9]),
                                np.eye(2)]), R, T)
    with pytest.raises(ConfigError, match=r"^Q\[0\] must be positive semi-definite; its "
                                          r"smallest eigenvalue is -1\.1e-12$"):
        QuadraticCost(np.diag([1.0, -1.1e-12]), R, T)
    with pytest.raises(ConfigError, match=r"^Q\[0\] must be positive semi-definite; its "
                                          r"smallest eigenvalue is -1\.1e-06$"):
        QuadraticCost(np.diag([1e6, -1.1e-6]), R, T)
    Qs = np.stack([np.eye(2)] * 3)
    Qs[2] = np.diag([1.0, -2.0])
    with pytest.raises(ConfigError, match=r"^Q\[2\] must be positive semi-definite; its "
                                          r"smallest eigenvalue is -2$"):
        QuadraticCost(Qs, R, T)
    Qs[2] = [[1.0, 0.5], [0.4, 1.0]]
    with pytest.raises(ConfigError, match=r"^Q\[2\] must be symmetric$"):
        QuadraticCost(Qs, R, T)
    QuadraticCost([[1.0, 0.5], [0.5 + 1e-13, 1.0]], R, T)  # rounding-level asymmetry
    for asym in ([[1.0, 0.5], [0.5 + 1e-7, 1.0]],  # beyond rtol 1e-10
                 [[1.0, 0.0], [1e-9, 1.0]]):  # beyond atol 1e-12 at a zero entry
        with pytest.raises(ConfigError, match=r"^Q\[0\] must be symmetric$"):
            QuadraticCost(asym, R, T)
    Rs = np.stack([np.eye(1), np.zeros((1, 1))])
    with pytest.raises(ConfigError, match=r"^R\[1\] must be positive definite; its smallest "
                                          r"eigenvalue is 0$"):
        QuadraticCost(np.eye(2), Rs, T)
    QuadraticCost(np.eye(2), [[1e-300]], T)  # any positive eigenvalue
    with pytest.raises(ConfigError, match=r"^R\[0\] must be symmetric$"):
        QuadraticCost(np.eye(2), [[1.0, 0.1], [0.0, 1.0]], T)


def test_quadratic_cost_refuses_bad_horizons_and_shapes() -> None:
    Q, R = np.eye(2), np.eye(1)
    for bad in (0, -1, True, 1.5, "3"):
        with pytest.raises(ConfigError, match=rf"^horizon must be a positive integer, got "
                                              rf"{repr(bad)}$"):
            QuadraticCost(Q, R, bad)  # type: ignore[arg-type]
    assert QuadraticCost(Q, R, np.int64(1)).horizon == 1  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^Q must have shape \(any, any\), got shape \(2,\)$"):
        QuadraticCost(np.ones(2), R, 3)
    with pytest.raises(ShapeError, match=r"^Q must have shape \(any, any\), got shape \(2, 3\)"):
        QuadraticCost(np.ones((2, 3)), R, 3)
    with pytest.raises(ShapeError, match=r"^R must have shape \(any, any\), got shape "
                                         r"\(1, 1, 1, 1\)$"):
        QuadraticCost(Q, np.ones((1, 1, 1, 1)), 3)
    with pytest.raises(ShapeError, match=r"^R must have shape \(any, any\), got shape \(1, 2\)"):
        QuadraticCost(Q, np.ones((1, 2)), 3)
    # a stack of non-square matrices is refused as non-square (last two axes)
    with pytest.raises(ShapeError, match=r"^Q must have shape \(any, any\), got shape "
                                         r"\(4, 2, 3\)$"):
        QuadraticCost(np.ones((4, 2, 3)), R, 3)
    with pytest.raises(ShapeError, match=r"^R must have shape \(any, any\), got shape "
                                         r"\(3, 1, 2\)$"):
        QuadraticCost(Q, np.ones((3, 1, 2)), 3)
    with pytest.raises(ShapeError, match=r"^Q must have shape \(4, 2, 2\), got shape "
                                         r"\(3, 2, 2\)$"):
        QuadraticCost(np.stack([Q] * 3), R, 3)
    with pytest.raises(ShapeError, match=r"^R must have shape \(3, 1, 1\), got shape "
                                         r"\(4, 1, 1\)$"):
        QuadraticCost(Q, np.stack([R] * 4), 3)
    with pytest.raises(ShapeError, match=r"^Q_final must have shape \(2, 2\), got shape \(3, 3\)"):
        QuadraticCost(Q, R, 3, Q_final=np.eye(3))
    with pytest.raises(ShapeError, match=r"^x_ref must have shape \(2,\), got shape \(3,\)$"):
        QuadraticCost(Q, R, 3, x_ref=np.zeros(3))
    with pytest.raises(ShapeError, match=r"^u_ref must have shape \(1,\), got shape \(2,\)$"):
        QuadraticCost(Q, R, 3, u_ref=np.zeros(2))
    with pytest.raises(ShapeError, match=r"^x_ref must have shape \(4, 2\), got shape \(3, 2\)"):
        QuadraticCost(Q, R, 3, x_ref=np.zeros((3, 2)))
    with pytest.raises(ShapeError, match=r"^u_ref must have shape \(3, 1\), got shape \(4, 1\)"):
        QuadraticCost(Q, R, 3, u_ref=np.zeros((4, 1)))


# --------------------------------------------------------------------------------------------
# Torque- and joint-limit costs (ch. 8 appendix, eq. (8.17))


def test_box_penalty_and_limit_model_by_hand() -> None:
    """c(v) = sum_i w_i (max(v - v_max, 0)^2 + max(v_min - v, 0)^2), h = H^U v_max + H^L v_min.

    Weights below and above 1; exact numbers (binary fractions): tolerance 0.
    """
    low, high = np.array([-1.0, -np.inf, 0.5]), np.array([2.0, 0.25, np.inf])
    w = np.array([0.5, 5.0, 0.25])
    V = np.array([[2.5, 0.0, 0.0],     # 0 above, 2 below
                  [-1.5, 1.25, 1.0],   # 0 below, 1 above
                  [0.0, -9.0, 0.5]])   # inside everywhere (2 at its bound)
    np.testing.assert_array_equal(box_penalty(V, low, high, w),
                                  [0.5 * 0.25 + 0.25 * 0.25, 0.5 * 0.25 + 5 * 1.0, 0.0])
    m = box_limit_model(V, low, high, w)
    np.testing.assert_array_equal(m.upper, [[0.5, 0, 0], [0, 5, 0], [0, 0, 0]])
    np.testing.assert_array_equal(m.lower, [[0, 0, 0.25], [0.5, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(m.H, m.upper + m.lower)
    np.testing.assert_array_equal(m.h, [[0.5 * 2.0, 0, 0.25 * 0.5], [0.5 * -1.0, 5 * 0.25, 0],
                                        [0, 0, 0]])


def test_torque_limit_cost_by_hand() -> None:
    """Values, the exact piecewise derivatives and the limit model; scalar weight broadcast."""
    cost = TorqueLimitCost([-1.0, -2.0], [1.0, 2.0], weight=4.0, horizon=2, n_x=3)
    np.testing.assert_array_equal(cost.weight, [4.0, 4.0])
    assert (cost.n_u, cost.n_x, cost.horizon) == (2, 3, 2)
    X = np.ones((3, 3))
    U = np.array([[1.5, -2.5], [0.0, 3.0]])
    np.testing.assert_array_equal(cost.values(X, U), [4 * 0.25 + 4 * 0.25, 4 * 1.0, 0.0])
    m = cost.quadratize(X, U)
    np.testing.assert_array_equal(m.lu, [[2 * 4 * 0.5, -2 * 4 * 0.5], [0.0, 2 * 4 * 1.0]])
    np.testing.assert_array_equal(m.luu, [np.diag([8.0, 8.0]), np.diag([0.0, 8.0])])
    for name, shape in (("lx", (3, 3)), ("lxx", (3, 3, 3)), ("lux", (2, 2, 3))):
        arr = getattr(m, name)
        assert arr.shape == shape, name
        np.testing.assert_array_equal(arr, 0.0)
    lm = cost.limit_model(U)
    np.testing.assert_array_equal(lm.h, [[4 * 1.0, 4 * -2.0], [0.0, 4 * 2.0]])
    with pytest.raises(ShapeError, match=r"^X must have shape \(3, 3\), got shape \(3, 2\)$"):
        cost.values(np.ones((3, 2)), U)
    with pytest.raises(ShapeError, match=r"^U must have shape \(2, 2\), got shape \(3, 2\)$"):
        cost.limit_model(np.zeros((3, 2)))


def test_joint_limit_cost_on_chosen_state_components_by_hand() -> None:
    """Indices [3, 1] of a 4-state: derivatives land on those components only; tolerance 0."""
    cost = JointLimitCost([-1.0, 0.0], [1.0, 0.5], weight=[2.0, 6.0], horizon=1, n_x=4, n_u=2,
                          indices=[3, 1])
    np.testing.assert_array_equal(cost.indices, [3, 1])
    X = np.array([[9.0, 1.0, 9.0, -1.5],   # index 3 below -1 by 0.5, index 1 above 0.5 by 0.5
                  [9.0, 0.25, 9.0, 0.0]])  # inside
    U = np.zeros((1, 2))
    np.testing.assert_array_equal(cost.values(X, U), [2 * 0.25 + 6 * 0.25, 0.0])
    m = cost.quadratize(X, U)
    np.testing.assert_array_equal(m.lx, [[0.0, 2 * 6 * 0.5, 0.0, -2 * 2 * 0.5], [0, 0, 0, 0]])
    np.testing.assert_array_equal(m.lxx[0], np.diag([0.0, 12.0, 0.0, 4.0]))
    np.testing.assert_array_equal(m.lxx[1], 0.0)
    for name, shape in (("lu", (1, 2)), ("luu", (1, 2, 2)), ("lux", (1, 2, 4))):
        arr = getattr(m, name)
        assert arr.shape == shape, name
        np.testing.assert_array_equal(arr, 0.0)
    lm = cost.limit_model(X)
    np.testing.assert_array_equal(lm.upper, [[0, 6, 0, 0], [0, 0, 0, 0]])
    np.testing.assert_array_equal(lm.lower, [[0, 0, 0, 2], [0, 0, 0, 0]])
    np.testing.assert_array_equal(lm.h, [[0, 6 * 0.5, 0, 2 * -1.0], [0, 0, 0, 0]])
    # default indices: the first n_j state components
    default = JointLimitCost([-1.0], [1.0], weight=1.0, horizon=1, n_x=2, n_u=1)
    np.testing.assert_array_equal(default.indices, [0])
    np.testing.assert_array_equal(default.values(np.array([[2.0, 5.0], [0.0, 5.0]]),
                                                 np.zeros((1, 1))), [1.0, 0.0])
    with pytest.raises(ShapeError, match=r"^U must have shape \(1, 2\), got shape \(1, 1\)$"):
        cost.values(X, np.zeros((1, 1)))
    with pytest.raises(ShapeError, match=r"^X must have shape \(2, 4\), got shape \(2, 3\)$"):
        cost.quadratize(np.zeros((2, 3)), U)


def test_limit_cost_arguments_at_their_boundaries() -> None:
    """Every message in full; index n_x - 1 and 0 accepted, n_x and -1 refused."""
    JointLimitCost([-1.0], [1.0], weight=1.0, horizon=1, n_x=3, n_u=1, indices=[2])
    JointLimitCost([-1.0], [1.0], weight=1.0, horizon=1, n_x=3, n_u=1, indices=[0])
    for idx in ([3], [-1]):
        with pytest.raises(ConfigError, match=rf"^joint limit indices \[{idx[0]}\] must be "
                                              r"distinct state indices in 0 \.\. 2$"):
            JointLimitCost([-1.0], [1.0], weight=1.0, horizon=1, n_x=3, n_u=1, indices=idx)
    with pytest.raises(ConfigError, match=r"^joint limit indices \[1, 1\] must be distinct"):
        JointLimitCost([-1.0, -1.0], [1.0, 1.0], weight=1.0, horizon=1, n_x=3, n_u=1,
                       indices=[1, 1])
    with pytest.raises(ShapeError, match=r"^joint limit indices must have shape \(2,\), got "
                                         r"shape \(1,\)$"):
        JointLimitCost([-1.0, -1.0], [1.0, 1.0], weight=1.0, horizon=1, n_x=3, n_u=1,
                       indices=[1])
    with pytest.raises(ConfigError, match=r"^torque limit weight must be > 0 for every "
                                          r"component, got \[1\.0, -1\.0\]$"):
        TorqueLimitCost([-1.0, -1.0], [1.0, 1.0], weight=[1.0, -1.0], horizon=1, n_x=1)
    with pytest.raises(ConfigError, match=r"^joint limit weight must be > 0 for every "
                                          r"component, got \[0\.0\]$"):
        JointLimitCost([-1.0], [1.0], weight=0.0, horizon=1, n_x=1, n_u=1)
    TorqueLimitCost([-1.0], [1.0], weight=1e-300, horizon=1, n_x=1)  # any positive weight
    with pytest.raises(ShapeError, match=r"^joint limit weight must have shape \(1,\), got "
                                         r"shape \(2,\)$"):
        JointLimitCost([-1.0], [1.0], weight=[1.0, 1.0], horizon=1, n_x=1, n_u=1)
    for cls, args, name in ((TorqueLimitCost, (1.0, 1, 1), "torque"),
                            (JointLimitCost, (1.0, 1, 1, 1), "joint")):
        with pytest.raises(BoundsError, match=rf"^{name} limit: lower bound 1 > upper bound 0 "
                                              r"at index 0; each lower bound"):
            cls([1.0], [0.0], *args)
        with pytest.raises(BoundsError, match=rf"^{name} limit bounds must not be NaN$"):
            cls([0.0], [np.nan], *args)
        with pytest.raises(ShapeError, match=rf"^{name} limit upper bound must have shape "
                                             r"\(1,\), got shape \(2,\)$"):
            cls([0.0], [1.0, 2.0], *args)
    for bad in (0, True, 2.0):
        with pytest.raises(ConfigError, match=rf"^horizon must be a positive integer, got "
                                              rf"{repr(bad)}$"):
            TorqueLimitCost([-1.0], [1.0], weight=1.0, horizon=bad, n_x=1)  # type: ignore[arg-type]
    one = np.int64(1)  # numpy integers are accepted
    assert TorqueLimitCost([-1.0], [1.0], weight=1.0, horizon=one, n_x=1).horizon == 1  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# SumCost and CostBase (docs/mutation/control_ilqg_driver.md, "Small files")


class _WideGradient:
    """A TrajectoryCost whose model's ``lx`` has one column more than the state (a bad term)."""

    def __init__(self, inner: QuadraticCost) -> None:
        self.inner = inner

    @property
    def horizon(self) -> int:
        return self.inner.horizon

    def values(self, X: FloatArray, U: FloatArray) -> FloatArray:
        return self.inner.values(X, U)

    def total(self, X: FloatArray, U: FloatArray) -> float:
        return self.inner.total(X, U)

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        m = self.inner.quadratize(X, U)
        return m._replace(lx=np.hstack([m.lx, np.zeros((m.lx.shape[0], 1))]))


def test_sum_cost_messages_in_full() -> None:
    T = 6
    a = QuadraticCost(np.eye(2), [[0.1]], T)
    with pytest.raises(ConfigError, match=full("SumCost needs at least one cost")):
        SumCost()
    with pytest.raises(ConfigError, match=full(
            "term 1 (object) is not a TrajectoryCost (needs horizon, values, total, "
            "quadratize)")):
        SumCost(a, object())  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=full(
            "all terms of a SumCost need the same horizon, got [6, 6, 7]")):
        SumCost(a, a, QuadraticCost(np.eye(2), [[0.1]], T + 1))
    X, U = np.zeros((T + 1, 2)), np.zeros((T, 1))
    with pytest.raises(ShapeError, match=full(
            "term 1 model lx must have shape (7, 2), got shape (7, 3)")):
        SumCost(a, _WideGradient(a)).quadratize(X, U)
    with pytest.raises(ShapeError, match=full(
            "term 2 model lx must have shape (7, 2), got shape (7, 3)")):
        SumCost(a, a, _WideGradient(a)).quadratize(X, U)


def test_sum_of_one_and_of_repeated_terms_by_hand() -> None:
    """SumCost(a) is a; SumCost(a, a, a) is 3 a (exact: sums of equal floats); seed 6."""
    rng = np.random.default_rng(6)
    T = 5
    a = QuadraticCost(_spd(rng, 2), [[0.3]], T, x_ref=rng.standard_normal(2))
    X, U = rng.standard_normal((T + 1, 2)), rng.standard_normal((T, 1))
    one, three = SumCost(a), SumCost(a, a, a)
    assert one.horizon == three.horizon == T and three.costs == (a, a, a)
    np.testing.assert_array_equal(one.values(X, U), a.values(X, U))
    np.testing.assert_array_equal(three.values(X, U), a.values(X, U) * 3)
    assert three.values(X, U).shape == (T + 1,)
    assert three.total(X, U) == pytest.approx(3 * a.total(X, U), rel=1e-15)
    m, m3 = a.quadratize(X, U), three.quadratize(X, U)
    assert m3.total == float(np.sum(m3.value))
    assert m3.total == pytest.approx(3 * m.total, rel=1e-14)  # 3 (a + b) vs 3a + 3b: ulps
    for name in QuadraticModel._fields:
        assert getattr(m3, name).shape == getattr(m, name).shape
        np.testing.assert_array_equal(getattr(m3, name), getattr(m, name) * 3, err_msg=name)


def test_cost_base_checks_and_total() -> None:
    """``_check`` names X and U with their shapes; ``total`` is the sum of ``values``."""
    rng = np.random.default_rng(7)
    T = 4
    cost = QuadraticCost(np.eye(3), np.eye(2), T)
    with pytest.raises(ShapeError, match=full("X must have shape (5, 3), got shape (4, 3)")):
        cost.values(np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ShapeError, match=full("U must have shape (4, 2), got shape (4, 3)")):
        cost.values(np.zeros((5, 3)), np.zeros((4, 3)))
    X, U = rng.standard_normal((T + 1, 3)), rng.standard_normal((T, 2))
    Xc, Uc = cost._check(X.tolist(), U.tolist())
    np.testing.assert_array_equal(Xc, X)
    np.testing.assert_array_equal(Uc, U)
    assert cost.total(X, U) == float(np.sum(cost.values(X, U)))
    assert cost.horizon == T


class _IntegerCost:
    """A TrajectoryCost that reports integer arrays (values 1, model fields 2)."""

    horizon = 3

    def values(self, X: FloatArray, U: FloatArray) -> FloatArray:
        return np.ones(4, dtype=np.int64)

    def total(self, X: FloatArray, U: FloatArray) -> float:
        return 4.0

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        shapes = [(4,), (4, 1), (3, 1), (4, 1, 1), (3, 1, 1), (3, 1, 1)]
        fields = [np.full(s, 2, dtype=np.int64) for s in shapes]  # integer on purpose
        return QuadraticModel(*fields)  # type: ignore[arg-type]


def test_sum_cost_returns_float64_for_integer_terms() -> None:
    """The sums are float64 arrays (what the planners' kernels take) whatever the terms give."""
    s = SumCost(_IntegerCost(), _IntegerCost())
    X, U = np.zeros((4, 1)), np.zeros((3, 1))
    v = s.values(X, U)
    assert v.dtype == np.float64
    np.testing.assert_array_equal(v, np.full(4, 2.0))
    for name, field in zip(QuadraticModel._fields, s.quadratize(X, U), strict=True):
        assert field.dtype == np.float64, name
        np.testing.assert_array_equal(field, np.full(field.shape, 4.0))
