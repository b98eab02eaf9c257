"""Gains, bounds, weight and desired trajectory of the tracking controllers (ch. 5.2.6).

Written against the survivors of the mutation run of ``control/tracking/gains.py`` and the
constructors of ``control/tracking/controllers.py``
(``docs/mutation/control_tracking_local_validation.md``): every message in full, the
tolerances of the weight's symmetry and PSD checks at and across their thresholds, the
differentiation of :meth:`DesiredTrajectory.from_positions` against the one-sided and central
second-order formulas written out by hand, and :meth:`DesiredTrajectory.at` row by row.
Deterministic (no random draws); tolerances next to each check.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from exact_message import full

from ocskills.control.tracking.controllers import (
    AccelerationTracker,
    DesiredTrajectory,
    InverseDynamicsPolicy,
    PDPolicy,
)
from ocskills.control.tracking.gains import (
    acceleration_weight,
    actuation_matrix,
    bound_vector,
    control_bounds,
    gain_vector,
    pd_gain_matrix,
)
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray


class _Toy:
    """Two joints, the first actuated (``S = e_0``), constant ``M``, zero bias."""

    actuation_matrix: Any = np.array([[1.0], [0.0]])

    def mass_matrix(self, q: Any) -> FloatArray:
        return np.array([[2.0, 0.5], [0.5, 1.0]])

    def bias(self, q: Any, qd: Any) -> FloatArray:
        return np.zeros(2)


def _traj(ydd: bool = True) -> DesiredTrajectory:
    y = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    return DesiredTrajectory(y, -y, 10.0 * y if ydd else None)


# -- gains.py ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("call", "message"), [
    (lambda: acceleration_weight(np.ones(3), 2), "weight must have shape (2,), got shape (3,)"),
    (lambda: acceleration_weight(np.eye(3), 2), "weight must have shape (2, 2), got shape (3, 3)"),
    (lambda: pd_gain_matrix(np.ones((2, 2)), 2, [0]),
     "gain matrix must have shape (1, 2), got shape (2, 2)"),
    (lambda: pd_gain_matrix(np.ones(2), 2, [0]), "gains must have shape (1,), got shape (2,)"),
    (lambda: control_bounds(np.ones(3), None, 2), "u_low must have shape (2,), got shape (3,)"),
    (lambda: control_bounds(None, np.ones(3), 2), "u_high must have shape (2,), got shape (3,)"),
    (lambda: gain_vector("k_pos", np.ones(3), 2), "k_pos must have shape (2,), got shape (3,)"),
])
def test_shape_messages_name_the_argument(call: Any, message: str) -> None:
    with pytest.raises(ShapeError, match=full(message)):
        call()


@pytest.mark.parametrize(("call", "name"), [
    (lambda: acceleration_weight("abc", 2), "weight"),
    (lambda: gain_vector("k_vel", "abc", 2), "k_vel"),
    (lambda: pd_gain_matrix("abc", 2, [0]), "gains"),
    (lambda: bound_vector("u_low", "abc", 2, 0.0), "u_low"),
])
def test_non_numeric_arguments_raise_our_shape_error(call: Any, name: str) -> None:
    """Defect (fixed): a string gave numpy's bare ``ValueError`` ('could not convert')."""
    with pytest.raises(ShapeError, match=rf"^{name} must be numeric, got str 'abc'$"):
        call()


def test_non_numeric_actuation_matrix_is_our_error() -> None:
    class Bad(_Toy):
        actuation_matrix = "abc"

    with pytest.raises(ShapeError,
                       match=full("model actuation matrix must be numeric, got str 'abc'")):
        actuation_matrix(Bad(), 2)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=full(
            "model actuation matrix must have shape (3, any), got shape (2, 1)")):
        actuation_matrix(_Toy(), 3)


def test_weight_forms_are_the_documented_matrices() -> None:
    """``None`` -> identity, a diagonal (ints promoted) -> ``diag``, a matrix as given."""
    np.testing.assert_array_equal(acceleration_weight(None, 2), np.eye(2))
    W = acceleration_weight([3, 5], 2)
    assert W.dtype == np.float64
    np.testing.assert_array_equal(W, np.diag([3.0, 5.0]))
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    np.testing.assert_array_equal(acceleration_weight(M, 2), M)


@pytest.mark.parametrize("W", [
    np.array([[1.0, 1.0], [1.0 + 1e-8, 1.0]]),  # 1e-8 > 1e-14 + 1e-12 * 1 (rtol 1e-5 passes it)
    np.array([[0.0, 1e-10], [0.0, 0.0]]),  # on zero entries only atol 1e-14 counts (1e-8 would)
    np.array([[1.0, 0.5], [0.0, 1.0]]),
])
def test_asymmetric_weights_are_refused(W: FloatArray) -> None:
    with pytest.raises(ConfigError, match=full("weight W must be symmetric")):
        acceleration_weight(W, 2)


def test_symmetry_tolerance_accepts_round_off() -> None:
    W = np.array([[1.0, 0.5], [0.5 + 1e-16, 1.0]])
    np.testing.assert_array_equal(acceleration_weight(W, 2), W)
    big = np.array([[1e6, 5e5], [5e5 + 1e-7, 1e6]])  # 1e-7 <= 1e-14 + 1e-12 * 5e5: relative
    np.testing.assert_array_equal(acceleration_weight(big, 2), big)


@pytest.mark.parametrize(("diag", "ok"), [
    ([0.0, 0.0], True),  # PSD, singular: a zero threshold of the wrong sign refuses it
    ([1.0, -1e-12], True),  # exactly at the threshold -1e-12 max(1, 1): accepted (strict <)
    ([1.0, -1.5e-12], False),  # past it (a floor of 2 instead of 1 would accept)
    ([100.0, -1e-11], True),  # scale 100: threshold -1e-10 (dividing would give -1e-14)
    ([100.0, -2e-10], False),
])
def test_psd_threshold_is_relative_to_the_largest_eigenvalue(diag: list[float], ok: bool) -> None:
    """Diagonal weights, whose eigenvalues ``eigvalsh`` returns exactly."""
    W = np.diag(diag)
    if ok:
        np.testing.assert_array_equal(acceleration_weight(W, 2), W)
    else:
        with pytest.raises(ConfigError, match=full(
                f"weight W must be positive semi-definite; its smallest eigenvalue is "
                f"{diag[1]:.3g}")):
            acceleration_weight(W, 2)


def test_bounds_keep_infinities_and_defaults() -> None:
    np.testing.assert_array_equal(bound_vector("u", [np.inf, 1], 2, 0.0), [np.inf, 1.0])
    np.testing.assert_array_equal(bound_vector("u", None, 2, -3.0), [-3.0, -3.0])
    lo, hi = control_bounds(None, 2.0, 2)
    np.testing.assert_array_equal(lo, [-np.inf, -np.inf])
    np.testing.assert_array_equal(hi, [2.0, 2.0])


# -- DesiredTrajectory ------------------------------------------------------------------------
@pytest.mark.parametrize(("y", "message"), [
    (np.zeros(3), "y must have shape (any, any), got shape (3,)"),
    (np.zeros((0, 2)), "y must have shape (any, any), got shape (0, 2)"),
    (np.zeros((2, 0)), "y must have shape (any, any), got shape (2, 0)"),
])
def test_trajectory_positions_must_be_a_nonempty_matrix(y: FloatArray, message: str) -> None:
    with pytest.raises(ShapeError, match=full(message)):
        DesiredTrajectory(y, y)


def test_trajectory_stores_float_arrays_and_checks_each_shape() -> None:
    traj = DesiredTrajectory([[1, 2]], [[3, 4]], [[5, 6]])  # type: ignore[arg-type]  # one row
    for arr, ref in ((traj.y, [[1, 2]]), (traj.yd, [[3, 4]]), (traj.ydd, [[5, 6]])):
        assert isinstance(arr, np.ndarray) and arr.dtype == np.float64
        np.testing.assert_array_equal(arr, ref)
    with pytest.raises(ShapeError, match=full("ydd must have shape (1, 2), got shape (2, 2)")):
        DesiredTrajectory(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((2, 2)))
    with pytest.raises(ShapeError, match=full("yd must have shape (1, 2), got shape (1, 3)")):
        DesiredTrajectory(np.zeros((1, 2)), np.zeros((1, 3)))


def test_from_positions_is_second_order_differences_by_hand() -> None:
    """y = t^3 (not reproduced exactly by second-order differences, so the end formulas
    matter), dt = 0.5: central ``(y[i+1] - y[i-1]) / (2 dt)`` inside,
    ``(-3 y0 + 4 y1 - y2) / (2 dt)`` and ``(y[-3] - 4 y[-2] + 3 y[-1]) / (2 dt)`` at the ends,
    the same on ``yd`` for ``ydd`` (1e-12). Three rows suffice."""
    dt = 0.5

    def diff(v: FloatArray) -> FloatArray:
        out = np.empty_like(v)
        out[1:-1] = (v[2:] - v[:-2]) / (2 * dt)
        out[0] = (-3 * v[0] + 4 * v[1] - v[2]) / (2 * dt)
        out[-1] = (v[-3] - 4 * v[-2] + 3 * v[-1]) / (2 * dt)
        return out

    for rows in (3, 5):
        t = dt * np.arange(rows)
        y = np.stack([t**3, 2 - t**3], axis=1)
        traj = DesiredTrajectory.from_positions(y, dt)
        np.testing.assert_allclose(traj.yd, diff(y), rtol=0, atol=1e-12)
        assert traj.ydd is not None
        np.testing.assert_allclose(traj.ydd, diff(diff(y)), rtol=0, atol=1e-12)
    assert DesiredTrajectory.from_positions(y, dt, with_acceleration=False).ydd is None


@pytest.mark.parametrize(("y", "dt", "error", "message"), [
    (np.zeros((2, 3)), 0.1, ConfigError,
     "y needs at least 3 rows (time steps) to differentiate, got 2"),
    (np.zeros((4, 2)), 0.0, ConfigError, "dt must be a positive time step [s], got 0.0"),
    (1.0, 0.1, ShapeError, "y must have shape (any, any), got shape ()"),
])
def test_from_positions_refuses(y: Any, dt: float, error: type, message: str) -> None:
    with pytest.raises(error, match=full(message)):
        DesiredTrajectory.from_positions(y, dt)


def test_at_returns_rows_and_holds_the_last() -> None:
    traj = _traj()
    for t, i in ((0, 0), (np.int64(1), 1), (2, 2), (7, 2)):
        y, yd, ydd = traj.at(t)  # type: ignore[arg-type]
        np.testing.assert_array_equal(y, traj.y[i])
        np.testing.assert_array_equal(yd, -traj.y[i])
        np.testing.assert_array_equal(ydd, 10.0 * traj.y[i])
    assert _traj(ydd=False).at(1)[2] is None
    for bad in (True, 1.5, -1):
        with pytest.raises(ConfigError, match=full(
                f"time step must be a non-negative integer, got {bad!r}")):
            traj.at(bad)  # type: ignore[arg-type]


# -- constructors -----------------------------------------------------------------------------
def test_pd_policy_actuated_joints() -> None:
    pol = PDPolicy(_traj(), 1.0, 0.5, actuated=[1])
    assert pol.actuated == (1,) and pol.n_u == 1
    for bad in ([], [0, 0], [2], [-1]):
        with pytest.raises(ConfigError, match=full(
                f"actuated must list distinct joint indices in 0..1, got {bad!r}")):
            PDPolicy(_traj(), 1.0, 0.5, actuated=bad)


def test_tracker_defaults_feedforward_and_keeps_its_weight() -> None:
    x = np.zeros(4)
    traj = _traj()
    default = AccelerationTracker(_Toy(), traj, 0.0, 0.0)
    assert default.feedforward is True
    np.testing.assert_array_equal(default.desired_acceleration(x, 1), traj.ydd[1])  # type: ignore[index]
    np.testing.assert_array_equal(default.weight, np.eye(2))
    weighted = InverseDynamicsPolicy(_Toy(), traj, 0.0, 0.0, weight=[3.0, 5.0])
    np.testing.assert_array_equal(weighted.weight, np.diag([3.0, 5.0]))
    with pytest.raises(ConfigError, match=full(
            "feedforward=True needs desired accelerations: build the trajectory with ydd "
            "(e.g. DesiredTrajectory.from_positions) or pass feedforward=False")):
        AccelerationTracker(_Toy(), _traj(ydd=False), 1.0, 1.0)
    for name, k_pos, k_vel in (("k_pos", np.ones(3), 1.0), ("k_vel", 1.0, np.ones(3))):
        with pytest.raises(ShapeError, match=full(f"{name} must have shape (2,), got shape (3,)")):
            AccelerationTracker(_Toy(), traj, k_pos, k_vel)
