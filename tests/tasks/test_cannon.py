"""Cannon toy task (ch. 10.5): closed-form ballistics against numerical integration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ocskills.core.exceptions import ConfigError, NonFiniteError
from ocskills.tasks import make_task


def _integrated_impact(alpha: float, v: float, wind: float, g: float = 9.81) -> float:
    def f(t: float, s: np.ndarray) -> np.ndarray:
        return np.array([s[2], s[3], wind, -g])

    def ground(t: float, s: np.ndarray) -> float:
        return s[1]

    ground.terminal = True  # type: ignore[attr-defined]
    ground.direction = -1  # type: ignore[attr-defined]
    s0 = [0.0, 0.0, v * np.cos(alpha), v * np.sin(alpha)]
    sol = solve_ivp(f, (0.0, 10.0), s0, events=ground, rtol=1e-11, atol=1e-12,
                    first_step=1e-6)
    return float(sol.y_events[0][-1][0])


def test_closed_form_matches_numerical_integration() -> None:
    task = make_task("cannon")
    rng = np.random.default_rng(0)
    for _ in range(5):
        ctx = task.sample_context(rng)
        par = np.array([rng.uniform(0.2, 1.4), rng.uniform(2.0, 10.0)])
        ref = _integrated_impact(par[0], par[1], ctx[1])
        # integrator tolerance 1e-11 relative: agreement to 1e-8 m
        np.testing.assert_allclose(task.impact_position(ctx, par), ref, atol=1e-8)


def test_cost_by_hand_and_vectorised() -> None:
    task = make_task("cannon")
    alpha, v, d, wind = np.pi / 4, 7.0, 5.0, 0.5
    t_star = 2 * v * np.sin(alpha) / 9.81
    x_star = v * np.cos(alpha) * t_star + 0.5 * wind * t_star**2
    assert task.cost([d, wind], [alpha, v]) == pytest.approx(20 * (x_star - d) ** 2, rel=1e-12)
    assert task.reward([d, wind], [alpha, v]) == pytest.approx(-20 * (x_star - d) ** 2)
    rng = np.random.default_rng(1)
    ctx = task.sample_context(rng, n=6)
    par = rng.uniform([0, 0], [np.pi / 2, 10], size=(6, 2))
    batch = task.cost(ctx, par)
    assert isinstance(batch, np.ndarray) and batch.shape == (6,)
    for i in range(6):
        assert batch[i] == pytest.approx(task.cost(ctx[i], par[i]), rel=1e-12)


def test_multimodal_without_wind_and_clipping() -> None:
    task = make_task("cannon")
    # without wind the range v^2 sin(2 alpha) / g is the same for alpha and pi/2 - alpha
    a = task.impact_position([0, 0], [0.3, 8.0])
    b = task.impact_position([0, 0], [np.pi / 2 - 0.3, 8.0])
    assert a == pytest.approx(b, rel=1e-12)
    # parameters outside the bounds are clipped: v = 20 acts as v = 10
    assert task.cost([5, 0], [0.5, 20.0]) == pytest.approx(task.cost([5, 0], [0.5, 10.0]))
    assert task.cost([5, 0], [0.5, 20.0], clip=False) != task.cost([5, 0], [0.5, 10.0])


def test_every_target_is_reachable() -> None:
    # tail wind: the best shot reaches beyond 10 m for every wind in [0, 1] N
    task = make_task("cannon")
    alphas = np.linspace(0, np.pi / 2, 400)
    reach = task.impact_position(np.zeros((400, 2)), np.stack([alphas, np.full(400, 10.0)], 1))
    assert reach.max() >= 10.0


def test_bad_inputs() -> None:
    task = make_task("cannon")
    with pytest.raises(ConfigError,
                       match=r"context must have shape \(2,\) or \(N, 2\), got \(3,\)"):
        task.cost([1.0, 2.0, 3.0], [0.1, 1.0])
    with pytest.raises(NonFiniteError,
                       match=r"context must be finite \(no NaN or inf\), found non-finite"):
        task.cost([1.0, np.nan], [0.1, 1.0])
    with pytest.raises(ConfigError, match=r"cannon needs mass > 0, gravity > 0 and weight >= 0"):
        make_task("cannon", mass=0.0)


def _by_hand(alpha: float, v: float, wind: float, mass: float, g: float) -> tuple[float, float]:
    """``(t^*, x^*)`` of ch. 10.5 by hand (closed-form ballistics, module docstring)."""
    t_star = 2 * v * np.sin(alpha) / g
    return t_star, v * np.cos(alpha) * t_star + wind / (2 * mass) * t_star**2


def test_flight_time_impact_and_trajectory_with_mass_and_gravity_not_one() -> None:
    # mass 2 kg and g = 9 so that wind / m and 1 / g are not the same as wind * m and g
    task = make_task("cannon", mass=2.0, gravity=9.0)
    alpha, v, d, wind = 0.7, 6.0, 4.0, 0.8
    t_star, x_star = _by_hand(alpha, v, wind, 2.0, 9.0)
    assert task.flight_time([alpha, v]) == pytest.approx(t_star, rel=1e-14)
    batch = task.flight_time([[alpha, v], [0.3, 2.0]])
    np.testing.assert_allclose(batch, [t_star, 2 * 2.0 * np.sin(0.3) / 9.0], rtol=1e-14)
    assert task.impact_position([d, wind], [alpha, v]) == pytest.approx(x_star, rel=1e-14)
    assert task.cost([d, wind], [alpha, v]) == pytest.approx(20 * (x_star - d) ** 2, rel=1e-12)
    traj = task.trajectory([d, wind], [alpha, v], n_points=5)
    t = np.linspace(0.0, t_star, 5)
    expected = np.stack([v * np.cos(alpha) * t + wind / 4.0 * t**2,
                         v * np.sin(alpha) * t - 4.5 * t**2], axis=1)
    np.testing.assert_allclose(traj, expected, rtol=0, atol=1e-13)
    # it starts at the origin, lands at x^* and peaks at v^2 sin^2(alpha) / (2 g) half-way
    np.testing.assert_allclose(traj[-1], [x_star, 0.0], atol=1e-13)
    assert traj[2, 1] == pytest.approx((v * np.sin(alpha)) ** 2 / 18.0, rel=1e-13)
    assert task.trajectory([d, wind], [alpha, v]).shape == (50, 2)  # default n_points


def test_parameters_are_clipped_to_both_bounds_by_default() -> None:
    task = make_task("cannon")
    ctx = [5.0, 0.4]
    # v = 20 acts as 10 (upper bound), alpha = -0.5 as 0 (lower bound: a flat shot, t^* = 0)
    for fast, slow in (([0.5, 20.0], [0.5, 10.0]), ([-0.5, 8.0], [0.0, 8.0])):
        assert task.flight_time(fast) == task.flight_time(slow)
        assert task.impact_position(ctx, fast) == task.impact_position(ctx, slow)
        assert task.cost(ctx, fast) == task.cost(ctx, slow)
        assert task.reward(ctx, fast) == -task.cost(ctx, slow)
        np.testing.assert_array_equal(task.trajectory(ctx, fast, 4), task.trajectory(ctx, slow, 4))
    assert task.flight_time([0.5, 20.0], clip=False) == pytest.approx(
        2 * 20.0 * np.sin(0.5) / 9.81, rel=1e-14)
    _, x_far = _by_hand(0.5, 20.0, 0.4, 1.0, 9.81)
    assert task.impact_position(ctx, [0.5, 20.0], clip=False) == pytest.approx(x_far, rel=1e-14)
    assert task.reward(ctx, [0.5, 20.0], clip=False) == pytest.approx(
        -20 * (x_far - 5.0) ** 2, rel=1e-12)
    assert isinstance(task.cost(ctx, [0.5, 8.0]), float)
    assert isinstance(task.reward(ctx, [0.5, 8.0]), float)


def test_cost_weight_and_option_boundaries() -> None:
    assert make_task("cannon", weight=0.0).cost([5.0, 0.0], [0.5, 3.0]) == 0.0
    half = make_task("cannon", weight=0.5, gravity=0.5)  # weights and g in (0, 1) are valid
    _, x_star = _by_hand(0.5, 3.0, 0.0, 1.0, 0.5)
    assert half.cost([5.0, 0.0], [0.5, 3.0]) == pytest.approx(0.5 * (x_star - 5) ** 2, rel=1e-12)
    for bad in ({"gravity": 0.0}, {"weight": -1e-9}, {"mass": -1.0}):
        with pytest.raises(ConfigError,
                           match=r"^cannon needs mass > 0, gravity > 0 and weight >= 0$"):
            make_task("cannon", **bad)


def test_contexts_are_drawn_inside_their_ranges() -> None:
    task = make_task("cannon", distance_range=(2.0, 3.0), wind_range=(0.5, 0.6))
    rng = np.random.default_rng(3)
    one = np.array([task.sample_context(rng) for _ in range(50)])
    many = task.sample_context(rng, n=50)
    for ctx in (one, many):
        assert ctx.shape == (50, 2)
        assert np.all(ctx >= [2.0, 0.5]) and np.all(ctx <= [3.0, 0.6])
        assert np.all(ctx.std(axis=0) > [0.2, 0.02])  # uniform: std 0.29 and 0.029


def test_bad_shapes_name_the_argument() -> None:
    task = make_task("cannon")
    with pytest.raises(ConfigError,
                       match=r"^context must have shape \(2,\) or \(N, 2\), got \(1, 1, 2\)$"):
        task.cost(np.zeros((1, 1, 2)), [0.1, 1.0])
    with pytest.raises(ConfigError,
                       match=r"^params must have shape \(2,\) or \(N, 2\), got \(1, 1, 2\)$"):
        task.cost([1.0, 0.5], np.zeros((1, 1, 2)))
    with pytest.raises(ConfigError,
                       match=r"^params must have shape \(2,\) or \(N, 2\), got \(3,\)$"):
        task.cost([1.0, 0.5], [0.1, 1.0, 2.0])
    with pytest.raises(NonFiniteError, match=r"^params must be finite"):
        task.cost([1.0, 0.5], [np.inf, 1.0])
    with pytest.raises(ConfigError,
                       match=r"^context \(3, 2\) and params \(4, 2\) do not broadcast$"):
        task.cost(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ConfigError,
                       match=r"^trajectory takes one context and one parameter vector$"):
        task.trajectory(np.zeros((2, 2)), [0.5, 1.0])
