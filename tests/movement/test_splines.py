"""Cubic-spline movement primitive (ch. 5.2.5)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.movement.splines import (
    Boundary,
    SplinePrimitive,
    evaluate_spline,
    fit_cubic_spline,
)


def _random_viapoints(rng: np.random.Generator, m: int = 6,
                      n_dof: int = 3) -> tuple[FloatArray, FloatArray]:
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.3, m - 1))])
    points = rng.normal(size=(m, n_dof))
    return times, points


@pytest.mark.parametrize("boundary", ["clamped", "natural"])
def test_interpolates_via_points(boundary: Boundary) -> None:
    rng = np.random.default_rng(0)
    times, points = _random_viapoints(rng)
    y, _, _ = evaluate_spline(fit_cubic_spline(times, points, boundary), times)
    np.testing.assert_allclose(y, points, rtol=0, atol=1e-12)  # tolerance 1e-12


def test_clamped_boundary_velocities() -> None:
    rng = np.random.default_rng(1)
    times, points = _random_viapoints(rng)
    v0, v1 = rng.normal(size=3), rng.normal(size=3)
    spline = fit_cubic_spline(times, points, "clamped", v0, v1)
    _, yd, _ = evaluate_spline(spline, times[[0, -1]])
    np.testing.assert_allclose(yd[0], v0, atol=1e-10)  # tolerance 1e-10
    np.testing.assert_allclose(yd[1], v1, atol=1e-10)
    # default: at rest at both ends
    _, yd0, _ = evaluate_spline(fit_cubic_spline(times, points), times[[0, -1]])
    np.testing.assert_allclose(yd0, 0.0, atol=1e-10)


def test_natural_boundary_zero_acceleration() -> None:
    rng = np.random.default_rng(2)
    times, points = _random_viapoints(rng)
    _, _, ydd = evaluate_spline(fit_cubic_spline(times, points, "natural"), times[[0, -1]])
    np.testing.assert_allclose(ydd, 0.0, atol=1e-9)  # tolerance 1e-9


def test_continuity_of_derivatives_at_interior_knots() -> None:
    rng = np.random.default_rng(3)
    times, points = _random_viapoints(rng)
    spline = fit_cubic_spline(times, points)
    eps = 1e-9
    inner = times[1:-1]
    left = evaluate_spline(spline, inner - eps)
    right = evaluate_spline(spline, inner + eps)
    scale = np.max(np.abs(evaluate_spline(spline, times)[2]))
    # velocity and acceleration jump by at most O(eps * max |third derivative|); tolerance 1e-6
    np.testing.assert_allclose(left[1], right[1], atol=1e-6 * scale)
    np.testing.assert_allclose(left[2], right[2], atol=1e-6 * scale)
    # the third derivative does jump: it is a cubic spline, not a single polynomial
    jumps = np.abs(spline(inner + eps, 3) - spline(inner - eps, 3))
    assert np.max(jumps) > 1e-3


def test_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(4)
    times, points = _random_viapoints(rng)
    spline = fit_cubic_spline(times, points, "clamped", 0.3, -0.2)
    t = rng.uniform(times[0] + 0.01, times[-1] - 0.01, size=20)
    h = 1e-6
    y_p, yd_p, _ = evaluate_spline(spline, t + h)
    y_m, yd_m, _ = evaluate_spline(spline, t - h)
    _, yd, ydd = evaluate_spline(spline, t)
    # central differences, error O(h^2) plus rounding; tolerance 1e-6
    np.testing.assert_allclose((y_p - y_m) / (2 * h), yd, atol=1e-6)
    np.testing.assert_allclose((yd_p - yd_m) / (2 * h), ydd, atol=1e-5)


def test_rests_outside_the_via_point_interval() -> None:
    times = np.array([0.1, 0.3, 0.6])
    points = np.array([[0.0], [1.0], [-0.5]])
    y, yd, ydd = evaluate_spline(fit_cubic_spline(times, points, "natural"), [0.0, 0.05, 1.0])
    np.testing.assert_allclose(y[:, 0], [0.0, 0.0, -0.5], rtol=0, atol=1e-12)  # 1e-12
    np.testing.assert_array_equal(yd, 0.0)
    np.testing.assert_array_equal(ydd, 0.0)
    # a grid time k dt that misses the last knot by rounding (3 * 0.1 > 0.3) is still inside
    prim = SplinePrimitive(np.array([0.0, 0.1, 0.3]), np.array([[0.0], [1.0], [0.0]]),
                           boundary="natural")
    _, yd_grid, _ = prim.desired_trajectory(0.1, 3)
    _, yd_end, _ = prim.evaluate([0.3])
    assert 3 * 0.1 > 0.3 and abs(yd_end[0, 0]) > 1.0
    np.testing.assert_allclose(yd_grid[3], yd_end[0], atol=1e-9)  # tolerance 1e-9


def test_desired_trajectory_grid_and_shapes() -> None:
    rng = np.random.default_rng(5)
    times, points = _random_viapoints(rng, m=4, n_dof=2)
    prim = SplinePrimitive(times, points)
    dt = 0.01
    T = int(round(prim.duration / dt)) + 5
    y, yd, ydd = prim.desired_trajectory(dt, T)
    assert y.shape == yd.shape == ydd.shape == (T + 1, 2)
    y_ref, _, _ = prim.evaluate(np.arange(T + 1) * dt)
    np.testing.assert_array_equal(y, y_ref)
    np.testing.assert_allclose(y[0], points[0], atol=1e-12)  # t_0 = 0 is on the grid
    np.testing.assert_allclose(y[-1], points[-1], atol=1e-12)  # resting past t_{m-1}


def test_vector_round_trip_positions_and_durations() -> None:
    rng = np.random.default_rng(6)
    times, points = _random_viapoints(rng, m=5, n_dof=2)
    times = times + 0.4  # a primitive that starts at t_0 = 0.4 s keeps its start time
    prim = SplinePrimitive(times, points, fix_start=True, fix_end=True, learn_durations=True,
                           position_lower=-5.0, position_upper=5.0,
                           duration_lower=0.01, duration_upper=1.0)
    w = prim.to_vector()
    assert w.shape == (prim.n_params,) == (3 * 2 + 4,)
    lo, hi = prim.bounds
    assert lo.shape == hi.shape == w.shape
    again = prim.from_vector(w)
    np.testing.assert_allclose(again.points, points, atol=0)
    np.testing.assert_allclose(again.times, times, atol=1e-14)  # cumulative sum of durations
    np.testing.assert_allclose(again.to_vector(), w, atol=1e-14)
    # a new vector changes only the free via-points and the times
    w_new = rng.uniform(lo, np.minimum(hi, 1.0))
    moved = prim.from_vector(w_new)
    np.testing.assert_array_equal(moved.points[[0, -1]], points[[0, -1]])
    assert moved.times[0] == 0.4
    np.testing.assert_allclose(moved.to_vector(), w_new, atol=1e-14)
    y, _, _ = moved.evaluate(moved.times)
    np.testing.assert_allclose(y, moved.points, atol=1e-12)  # still interpolates; 1e-12
    # the copy keeps every bound (a copy with a default duration_upper = inf would not)
    for copy in (again, moved):
        assert (copy.duration_lower, copy.duration_upper) == (0.01, 1.0)
        np.testing.assert_array_equal(copy.bounds[0], lo)
        np.testing.assert_array_equal(copy.bounds[1], hi)


def test_parameter_layout_without_durations() -> None:
    points = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    prim = SplinePrimitive(np.array([0.0, 0.5, 1.0]), points)  # first via-point fixed by default
    np.testing.assert_array_equal(prim.to_vector(), [2.0, 3.0, 4.0, 5.0])
    free_all = SplinePrimitive(np.array([0.0, 0.5, 1.0]), points, fix_start=False)
    assert free_all.n_params == 6
    # from_vector with fixed times keeps them and moves only the free via-points (exact)
    moved = prim.from_vector([-1.0, 0.5, 3.0, 2.0])
    np.testing.assert_array_equal(moved.times, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(moved.points, [[0.0, 1.0], [-1.0, 0.5], [3.0, 2.0]])
    y, _, _ = moved.evaluate([0.5, 1.0])
    np.testing.assert_allclose(y, [[-1.0, 0.5], [3.0, 2.0]], atol=1e-12)  # interpolates; 1e-12
    bounded = SplinePrimitive(np.array([0.0, 0.5, 1.0]), points, position_lower=-5.0,
                              position_upper=5.0)
    with pytest.raises(BoundsError, match=r"^spline parameters\[2\] = 6 lies outside its "
                                          r"bounds \[-5, 5\]$"):
        bounded.from_vector([2.0, 3.0, 6.0, 5.0])


def test_tracked_by_inverse_dynamics_controller() -> None:
    """The spline is a desired trajectory for the tracking controllers of ch. 5.2.6."""
    from ocskills.control.tracking.controllers import InverseDynamicsPolicy

    class UnitMass:  # double integrator qdd = u: B = I, n = 0
        actuation_matrix = np.eye(2)

        def mass_matrix(self, q: ArrayLike) -> FloatArray:
            return np.eye(2)

        def bias(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
            return np.zeros(2)

    times = np.array([0.0, 0.2, 0.5])
    points = np.array([[0.0, 0.0], [0.5, -0.3], [1.0, 0.2]])
    prim = SplinePrimitive(times, points)
    dt, T = 0.001, 500
    policy = InverseDynamicsPolicy(UnitMass(), prim.tracking_trajectory(dt, T),
                                   k_pos=400.0, k_vel=40.0)
    x = np.zeros(4)
    err = 0.0
    for t in range(T):
        u = policy.act(x, t)
        x = np.concatenate([x[:2] + dt * x[2:] + 0.5 * dt**2 * u, x[2:] + dt * u])
        err = max(err, float(np.max(np.abs(x[:2] - prim.evaluate([(t + 1) * dt])[0][0]))))
    assert err < 1e-3  # [m]; feed-forward + PD on a zero-order hold, dt = 1 ms


def test_bad_inputs_raise_package_errors() -> None:
    with pytest.raises(ConfigError, match="strictly increasing"):
        fit_cubic_spline([0.0, 0.5, 0.5], np.zeros((3, 1)))
    with pytest.raises(ConfigError, match="strictly increasing"):
        fit_cubic_spline([0.0, 0.6, 0.5], np.zeros((3, 1)))
    with pytest.raises(ShapeError, match=r"points must have shape \(3, any\), got shape \(2, 1\)"):
        fit_cubic_spline([0.0, 0.5, 1.0], np.zeros((2, 1)))
    with pytest.raises(ShapeError, match=r"times must have shape \(any,\), got shape \(1,\)"):
        fit_cubic_spline([0.0], np.zeros((1, 1)))
    with pytest.raises(ShapeError,
                       match=r"start_velocity must have shape \(2,\), got shape \(3,\)"):
        fit_cubic_spline([0.0, 1.0], np.zeros((2, 2)), start_velocity=np.zeros(3))
    with pytest.raises(NonFiniteError,
                       match=r"times must be finite \(no NaN or inf\), found non-finite entries"):
        fit_cubic_spline([0.0, np.nan, 1.0], np.zeros((3, 1)))
    with pytest.raises(NonFiniteError,
                       match=r"points must be finite \(no NaN or inf\), found non-finite entries"):
        fit_cubic_spline([0.0, 0.5, 1.0], [[0.0], [np.nan], [1.0]])
    with pytest.raises(ConfigError, match="boundary"):
        fit_cubic_spline([0.0, 1.0], np.zeros((2, 1)), boundary="periodic")  # type: ignore[arg-type]
    prim = SplinePrimitive(np.array([0.0, 0.5, 1.0]), np.zeros((3, 2)), position_lower=-1.0,
                           position_upper=1.0)
    with pytest.raises(ShapeError, match=r"w must have shape \(4,\), got shape \(3,\)"):
        prim.from_vector(np.zeros(3))
    with pytest.raises(NonFiniteError,
                       match=r"w must be finite \(no NaN or inf\), found non-finite entries at"):
        prim.from_vector([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(BoundsError, match="outside its bounds"):
        prim.from_vector([0.0, 2.0, 0.0, 0.0])
    with pytest.raises(BoundsError,
                       match=r"via-point position: lower bound 1 > upper bound 0 at index 0; each"):
        SplinePrimitive(np.array([0.0, 1.0]), np.zeros((2, 1)), position_lower=1.0,
                        position_upper=0.0)
    with pytest.raises(BoundsError,
                       match=r"duration_lower must be a finite positive duration \[s\], got 0\.0"):
        SplinePrimitive(np.array([0.0, 1.0]), np.zeros((2, 1)), learn_durations=True,
                        duration_lower=0.0)
    with pytest.raises(BoundsError, match="initial spline parameters"):
        SplinePrimitive(np.array([0.0, 1.0]), np.array([[0.0], [3.0]]), position_upper=1.0)
    with pytest.raises(ConfigError, match="no parameters"):
        SplinePrimitive(np.array([0.0, 1.0]), np.zeros((2, 1)), fix_end=True)
    with pytest.raises(ConfigError, match=r"dt must be a positive time step \[s\], got 0\.0"):
        prim.desired_trajectory(0.0, 10)
    with pytest.raises(ConfigError, match=r"T must be a non-negative number of steps, got -1"):
        prim.desired_trajectory(0.01, -1)


def test_primitive_passes_its_velocities_and_converts_its_inputs() -> None:
    """The primitive's clamped velocities reach the spline; lists are converted (1e-10)."""
    prim = SplinePrimitive([0.0, 0.5, 1.0], [[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]],  # type: ignore[arg-type]
                           start_velocity=[0.3, -0.2], end_velocity=[1.5, 0.0])
    assert isinstance(prim.times, np.ndarray) and isinstance(prim.points, np.ndarray)
    _, yd, _ = prim.evaluate([0.0, 1.0])
    np.testing.assert_allclose(yd, [[0.3, -0.2], [1.5, 0.0]], atol=1e-10)
    y, _, _ = prim.desired_trajectory(0.1, 0)  # T = 0: the start sample only
    np.testing.assert_array_equal(y, [[0.0, 1.0]])
    for T in (2.5, True):
        with pytest.raises(ConfigError, match=rf"^T must be a non-negative number of steps, got "
                                              rf"{T!r}$"):
            prim.desired_trajectory(0.1, T)  # type: ignore[arg-type]
    with pytest.raises(NonFiniteError, match=r"^start_velocity must be finite"):
        SplinePrimitive(np.array([0.0, 1.0]), np.zeros((2, 1)), start_velocity=np.inf)
    with pytest.raises(ShapeError, match=r"^t must have shape \(any,\), got shape \(1, 2\)$"):
        prim.evaluate([[0.0, 1.0]])


def test_primitive_messages_in_full() -> None:
    times, points = np.array([0.0, 0.5, 1.0]), np.zeros((3, 2))
    for name in ("position_lower", "position_upper"):
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape \(3,\)$"):
            SplinePrimitive(times, points, **{name: np.zeros(3)})  # type: ignore[arg-type]
    with pytest.raises(BoundsError, match=r"^duration: lower bound 1 > upper bound 0\.5"):
        SplinePrimitive(times, points, duration_lower=1.0, duration_upper=0.5)
    with pytest.raises(ConfigError, match=re.escape(
            "a spline with 2 via-points, both fixed and fixed times, has no parameters; add "
            "via-points, free an end point or set learn_durations=True")):
        SplinePrimitive(np.array([0.0, 1.0]), np.zeros((2, 1)), fix_end=True)
    with pytest.raises(BoundsError, match=r"^initial spline parameters\[0\] = 3 lies outside"):
        SplinePrimitive(np.array([0.0, 1.0]), np.array([[0.0], [3.0]]), position_upper=1.0)


def test_fit_messages_name_the_argument_and_the_first_bad_step() -> None:
    """Full messages of ``fit_cubic_spline``'s checks (times, points, both velocities)."""
    with pytest.raises(ShapeError, match=re.escape(
            "times must have shape (any,), got shape (2, 2)")):
        fit_cubic_spline(np.zeros((2, 2)), np.zeros((2, 1)))
    # steps 2, 1, 0, -0.5: the first non-increasing one is times[2] -> times[3]
    with pytest.raises(ConfigError, match=re.escape(
            "via-point times must be strictly increasing, got times[2] = 3 >= times[3] = 3")):
        fit_cubic_spline([0.0, 2.0, 3.0, 3.0, 2.5], np.zeros((5, 1)))
    with pytest.raises(ShapeError, match=re.escape(
            "points must have shape (2, any), got shape (2, 0)")):
        fit_cubic_spline([0.0, 1.0], np.zeros((2, 0)))
    for key in ("start_velocity", "end_velocity"):
        for value in (np.inf, [0.0, np.nan]):
            with pytest.raises(NonFiniteError, match=re.escape(
                    f"{key} must be finite (no NaN or inf), found non-finite entries")):
                velocities: dict[str, ArrayLike] = {key: value}
                fit_cubic_spline([0.0, 1.0], np.zeros((2, 2)), "clamped", **velocities)
    # natural splines ignore the velocities, even non-finite ones
    natural = fit_cubic_spline([0.0, 1.0], [[0.0], [1.0]], "natural", start_velocity=np.inf)
    np.testing.assert_allclose(natural(0.5), [0.5], rtol=0, atol=1e-15)
    # the fitted spline does not extrapolate (NaN outside [t_0, t_end]; evaluate_spline clips)
    for spline in (natural, fit_cubic_spline([0.0, 1.0], [[0.0], [1.0]])):
        assert np.isnan(spline(1.5)).all() and np.isnan(spline(-0.5)).all()


@pytest.mark.parametrize("knots, t, moving", [
    ([0.0, 5.0, 10.0], 10.0 + 5e-12, True),  # slack 1e-12 * 10 = 1e-11: still the last knot
    ([0.0, 1.5], 1.5 + 1.8e-12, False),  # slack 1.5e-12: already past the end
    ([0.0, 1.0], 1.0 + 0.9e-12, True),  # slack 1e-12 (max(1, |t|)): the last knot
])
def test_slack_at_the_last_knot_scales_with_the_knot_times(knots: list[float], t: float,
                                                           moving: bool) -> None:
    """A grid time off by rounding at the last knot keeps the end velocity ``v_1 = 2``."""
    m = len(knots)
    spline = fit_cubic_spline(knots, np.linspace(0.0, 1.0, m)[:, None], end_velocity=2.0)
    y, yd, _ = evaluate_spline(spline, [t])
    np.testing.assert_allclose(y, [[1.0]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(yd, [[2.0 if moving else 0.0]], rtol=1e-9, atol=0)
