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
