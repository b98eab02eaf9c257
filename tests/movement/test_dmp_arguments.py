"""DMP checks, defaults and derived laws written against the mutation run's survivors.

See docs/mutation/movement_dmp_splines_pmp.md: every message in full, each boundary on both
sides, each default against the explicit call, and the finite differences of the imitation
against polynomials they are exact for.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.movement import (
    VIAPOINT_DMP_CONFIG,
    DmpParameters,
    DmpPolicy,
    demonstration_derivatives,
    dmp_affine_law,
    dmp_rollout,
    dmp_step,
    pd_affine_law,
)
from ocskills.movement.dmp.primitive import acceleration, drive

CFG = VIAPOINT_DMP_CONFIG


def test_pd_affine_law_needs_t_samples_and_names_each_array() -> None:
    """Length ``T`` suffices (entries past ``T - 1`` are unused); shorter ones are named."""
    T = 4
    y, yd, ydd = np.arange(5.0), np.arange(5.0) ** 2, np.arange(5.0) ** 3
    K, k = pd_affine_law(y, yd, 3.0, 2.0, T, ydd)
    Kt, kt = pd_affine_law(y[:T], yd[:T], 3.0, 2.0, T, ydd[:T])
    np.testing.assert_array_equal(K, Kt)
    np.testing.assert_array_equal(k, kt)
    # u_t = ydd_t + 3 (y_t - q_t) + 2 (yd_t - qd_t): k_t = 3 y_t + 2 yd_t + ydd_t, K_t = -[3, 2]
    np.testing.assert_array_equal(k[:, 0], 3.0 * y[:T] + 2.0 * yd[:T] + ydd[:T])
    np.testing.assert_array_equal(K[:, 0], np.tile([-3.0, -2.0], (T, 1)))
    for name, args in (("y", (y[:3], yd, None)), ("yd", (y, yd[:3], None)),
                       ("ydd", (y, yd, ydd[:3]))):
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(4,\), got shape \(3,\)$"):
            pd_affine_law(args[0], args[1], 3.0, 2.0, T, args[2])
    with pytest.raises(ShapeError, match=r"^y must have shape \(any,\), got shape \(5, 1\)$"):
        pd_affine_law(y[:, None], yd, 3.0, 2.0, T)


def test_pd_affine_law_gains_are_float_arrays() -> None:
    """Integer gains give the float64 law the compiled evaluation takes (per-step gains too)."""
    K, k = pd_affine_law(np.ones(4), np.ones(4), 3, 2, 3)
    assert K.dtype == np.float64 and k.dtype == np.float64
    K2, _ = pd_affine_law(np.ones(4), np.ones(4), [1, 2, 3], [4, 5, 6], 3)
    assert K2.dtype == np.float64
    np.testing.assert_array_equal(K2[:, 0], -np.array([[1, 4], [2, 5], [3, 6]], dtype=float))


def test_dmp_affine_law_default_has_no_feedforward() -> None:
    """The default is the thesis' PD law without ``ydd`` (seed 3)."""
    theta = np.concatenate([np.random.default_rng(3).normal(size=10) * 30, [40.0, 5.0]])
    default = dmp_affine_law(theta, CFG, 0.0, 1.0, 0.01, 50)
    plain = dmp_affine_law(theta, CFG, 0.0, 1.0, 0.01, 50, feedforward=False)
    ff = dmp_affine_law(theta, CFG, 0.0, 1.0, 0.01, 50, feedforward=True)
    np.testing.assert_array_equal(default[1], plain[1])
    assert np.abs(ff[1] - default[1]).max() > 1.0


def test_policy_copies_keep_every_option() -> None:
    """with_goal / with_start / with_parameters / with_config equal a fresh policy (seed 4)."""
    rng = np.random.default_rng(4)
    params = DmpParameters(rng.normal(size=(2, 10)) * 20, np.array([30.0, 40.0]),
                           np.array([5.0, 6.0]))
    options: dict[str, Any] = dict(n_steps=20, method="rk4", substeps=2, feedforward=True,
                   weight_noise=rng.normal(size=(20, 2, 10)))
    pol = DmpPolicy(CFG, params, [0.0, 0.5], [1.0, -1.0], 0.01, **options)
    other = DmpParameters(params.weights * 0.5, params.k_pos, params.k_vel)
    slow = dataclasses.replace(CFG, tau=0.2)
    cases = [
        (pol.with_goal([2.0, 0.0]), DmpPolicy(CFG, params, [0.0, 0.5], [2.0, 0.0], 0.01,
                                               **options)),
        (pol.with_start([0.3, 0.1]), DmpPolicy(CFG, params, [0.3, 0.1], [1.0, -1.0], 0.01,
                                                **options)),
        (pol.with_parameters(other), DmpPolicy(CFG, other, [0.0, 0.5], [1.0, -1.0], 0.01,
                                               **options)),
        (pol.with_config(tau=0.2), DmpPolicy(slow, params, [0.0, 0.5], [1.0, -1.0], 0.01,
                                             **options)),
    ]
    x = np.array([0.1, 0.2, 0.0, 0.0])
    for copy, fresh in cases:
        assert copy.desired.y.shape == (21, 2)  # n_steps kept (the default would be 50)
        np.testing.assert_array_equal(copy.desired.y, fresh.desired.y)  # rk4, substeps, noise
        np.testing.assert_array_equal(copy.act(x, 3), fresh.act(x, 3))  # feedforward kept


def test_demonstration_derivatives_are_second_order_at_the_ends() -> None:
    """On a quadratic, second-order differences are exact everywhere, ends included (1e-9)."""
    dt = 0.1
    t = np.arange(6) * dt
    y = np.column_stack([3.0 * t**2 - t + 2.0, -0.5 * t**2])
    yd, ydd = demonstration_derivatives(y, dt)
    np.testing.assert_allclose(yd, np.column_stack([6.0 * t - 1.0, -t]), atol=1e-9)
    np.testing.assert_allclose(ydd, np.tile([6.0, -1.0], (6, 1)), atol=1e-9)
    # each derivative uses the one-sided second-order formula at both ends, e.g.
    # yd_0 = (-3 y_0 + 4 y_1 - y_2) / (2 dt), on y = sin(t) (1e-12 relative: the same sums)
    h = 0.02
    q = np.sin(np.arange(21) * h)[:, None]
    d1, d2 = demonstration_derivatives(q, h)
    for f, d in ((q, d1), (d1, d2)):
        np.testing.assert_allclose(d[0], (-3 * f[0] + 4 * f[1] - f[2]) / (2 * h), rtol=1e-12)
        np.testing.assert_allclose(d[-1], (3 * f[-1] - 4 * f[-2] + f[-3]) / (2 * h), rtol=1e-12)
    three = demonstration_derivatives(y[:3], dt)  # the shortest demonstration
    np.testing.assert_allclose(three[1], np.tile([6.0, -1.0], (3, 1)), atol=1e-9)
    with pytest.raises(ConfigError,
                       match="^" + re.escape("a demonstration needs at least 3 samples, got 2")
                       + "$"):
        demonstration_derivatives(y[:2, :1], dt)  # 2 samples of 1 DoF: the count named
    with pytest.raises(ShapeError, match=r"^y must have shape \(any, any\), got shape \(6,\)$"):
        demonstration_derivatives(y[:, 0], dt)


def test_dmp_step_defaults_and_state_checks() -> None:
    """One Euler step by default (against the update written out, 1e-12); y, yd named."""
    rng = np.random.default_rng(5)
    w = rng.normal(size=(2, 10)) * 30
    y0, g, y, yd = np.array([0.0, 0.5]), np.array([1.0, -1.0]), rng.normal(size=2), \
        rng.normal(size=2)
    t, dt = 0.05, 0.01
    one = dmp_step(y, yd, t, y0, g, w, CFG, dt)
    ydd = acceleration(y, yd, g, drive(t, y0, g, w, CFG), CFG)
    np.testing.assert_allclose(one[0], y + dt * yd, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(one[1], yd + dt * ydd, rtol=1e-12, atol=1e-12)
    two = dmp_step(y, yd, t, y0, g, w, CFG, dt, substeps=2)
    assert np.abs(two[1] - one[1]).max() > 1e-6
    for name, args in (("y", (np.zeros(3), yd)), ("yd", (y, np.zeros(3)))):
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape \(3,\)$"):
            dmp_step(args[0], args[1], t, y0, g, w, CFG, dt)


def test_start_velocity_against_the_closed_form() -> None:
    """Zero weights, schaal-unscaled: ``x = [y - g, yd]`` solves ``xd = M x`` exactly.

    ``x(t) = expm(M t) x(0)`` with ``M = [[0, 1], [-a_z b_z / tau^2, -a_z / tau]]``; RK4 with 8
    sub-steps of 1.25 ms is accurate to 1e-9 here (|x| ~ 1).
    """
    from scipy.linalg import expm

    cfg = dataclasses.replace(CFG, form="schaal-unscaled")
    M = np.array([[0.0, 1.0], [-cfg.alpha_z * cfg.beta_z / cfg.tau**2, -cfg.alpha_z / cfg.tau]])
    y0, g, v0 = np.array([0.2, -0.4]), np.array([1.0, 0.5]), np.array([3.0, -2.0])
    tr = dmp_rollout(np.zeros((2, 10)), y0, g, cfg, 0.01, 30, start_yd=v0, method="rk4",
                     substeps=8)
    np.testing.assert_array_equal(tr.yd[0], v0)
    for d in range(2):
        x = np.array([expm(M * t) @ [y0[d] - g[d], v0[d]] for t in tr.t])
        np.testing.assert_allclose(tr.y[:, d] - g[d], x[:, 0], atol=1e-9)
        np.testing.assert_allclose(tr.yd[:, d], x[:, 1], atol=1e-8)
    with pytest.raises(ShapeError, match=r"^start_yd must have shape \(2,\), got shape \(3,\)$"):
        dmp_rollout(np.zeros((2, 10)), y0, g, cfg, 0.01, 30, start_yd=np.zeros(3))


def test_rollout_argument_checks_in_full() -> None:
    w = np.zeros((2, 10))
    one = dmp_rollout(w, [0.0, 0.0], [1.0, 1.0], CFG, 0.01, 1)  # one step is enough
    assert one.y.shape == (2, 2)
    for bad in (True, 0):
        with pytest.raises(ConfigError, match=rf"^n_steps must be a positive integer, got {bad}$"):
            dmp_rollout(w, [0.0, 0.0], [1.0, 1.0], CFG, 0.01, bad)
        with pytest.raises(ConfigError, match=rf"^substeps must be a positive integer, got {bad}$"):
            dmp_rollout(w, [0.0, 0.0], [1.0, 1.0], CFG, 0.01, 5, substeps=bad)
    cases = [
        (np.zeros(10), [0.0], [1.0], r"weights must have shape \(any, any\), got shape \(10,\)"),
        (np.zeros((0, 10)), [], [], r"weights must have shape \(any, 10\), got shape \(0, 10\)"),
        (w, [0.0, 0.0, 0.0], [1.0, 1.0], r"start must have shape \(2,\), got shape \(3,\)"),
        (w, [0.0, 0.0], [1.0], r"goal must have shape \(2,\), got shape \(1,\)"),
    ]
    for weights, start, goal, message in cases:
        with pytest.raises(ShapeError, match="^" + message + "$"):
            dmp_rollout(weights, start, goal, CFG, 0.01, 5)
    with pytest.raises(ShapeError, match=r"^weight_noise must have shape \(5, 2, 10\), got "
                                         r"shape \(4, 2, 10\)$"):
        dmp_rollout(w, [0.0, 0.0], [1.0, 1.0], CFG, 0.01, 5, weight_noise=np.zeros((4, 2, 10)))


def test_overflowing_forcing_term_is_our_error_without_warnings() -> None:
    """Weights of 1e308 overflow inside the drive: our ConfigError, no RuntimeWarning first."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ConfigError, match=r"^the DMP's forcing term overflows: its weights "
                                              r"\(largest 1e\+308\) are too large for double "
                                              r"precision$"):
            dmp_rollout(np.full((1, 10), 1e308), [0.0], [1.0], CFG, 0.01, 50)
        # RK4 diverging: our DivergenceError, again without an overflow warning first
        with pytest.raises(DivergenceError, match=r"^DMP integration diverged at step \d+ \(t = "
                                                  r"\S+ s\): reduce dt \(got 1e\+06 s, rk4, 1 "
                                                  r"substeps\) or the weights$"):
            dmp_rollout(np.zeros((1, 10)), [0.0], [1.0], CFG, 1e6, 50, method="rk4")


def test_divergence_names_the_first_non_finite_sample() -> None:
    """Euler at ``dt = 0.5`` s diverges at the sample the hand recursion gives, named with ``k dt``.

    ``y0 = g = 0`` with zero weights makes ``b = 0`` in every form, so with ``yd(0) = 1`` the
    roll-out is ``x_{k+1} = [[1, h], [-h a_y, 1 - h a_v]] x_k`` (``a_y = alpha_z beta_z /
    tau^2``, ``a_v = alpha_z / tau``; the kernel's operations written out in floats) and
    ``ydd_k = alpha_z (beta_z (g - y_k) - tau yd_k) / tau^2`` (:func:`acceleration`). The first
    sample with a non-finite ``y``, ``yd`` or ``ydd`` is named: ``ydd`` overflows first (one
    sample before ``yd``, two before ``y``), so ``n_steps`` one short of it is finite, and at
    it and two steps later (all three infinite) the error names it; an ``or`` of the tests, the
    first sample where all are infinite, a test over all of ``y`` at once, or ``t = k / dt``
    would not; no RuntimeWarning comes first. Before the fix the last acceleration overflowed
    with a RuntimeWarning and the roll-out returned an infinite ``ydd``.
    """
    h = 0.5
    ay, av = CFG.alpha_z * CFG.beta_z / CFG.tau**2, CFG.alpha_z / CFG.tau
    first: dict[str, int] = {}
    y, v = np.float64(0.0), np.float64(1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(2000):
            a = CFG.alpha_z * (CFG.beta_z * (0.0 - y) - CFG.tau * v) / CFG.tau**2 + 0.0
            for name, value in (("y", y), ("yd", v), ("ydd", a)):
                if not np.isfinite(value):
                    first.setdefault(name, k)
            if len(first) == 3:
                break
            y, v = y + h * v, v + h * (0.0 - ay * y - av * v + 0.0)
    bad = first["ydd"]
    assert bad + 1 == first["yd"] and bad + 2 == first["y"] and bad > 100
    args = (np.zeros((1, CFG.n_basis)), [0.0], [0.0], CFG, h)
    ok = dmp_rollout(*args, bad - 1, start_yd=[1.0])
    assert np.all(np.isfinite(ok.y)) and np.all(np.isfinite(ok.yd)) and np.all(
        np.isfinite(ok.ydd))
    message = (rf"^DMP integration diverged at step {bad} \(t = {bad * h:g} s\): reduce dt "
               r"\(got 0\.5 s, euler, 1 substeps\) or the weights$")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the overflow is our error, not a RuntimeWarning first
        for n_steps in (bad, bad + 1, bad + 3):
            with pytest.raises(DivergenceError, match=message):
                dmp_rollout(*args, n_steps, start_yd=[1.0])
        # at dt = 3 s the states reach y = -inf, yd = +inf: ydd's inf - inf is no warning either
        with pytest.raises(DivergenceError, match=r"^DMP integration diverged at step \d+ "):
            dmp_rollout(*args[:-1], 3.0, 500, start_yd=[1.0])


def test_acceleration_pd_default_and_its_feedforward_check() -> None:
    """``AccelerationPD`` adds no ``ydd`` by default and names what feed-forward needs."""
    from ocskills.control.tracking.controllers import DesiredTrajectory
    from ocskills.movement.dmp.policy import AccelerationPD

    y, yd, ydd = np.array([[0.5], [1.0]]), np.array([[0.2], [0.4]]), np.array([[9.0], [8.0]])
    kp, kv = np.array([3.0]), np.array([2.0])
    pd = AccelerationPD(DesiredTrajectory(y, yd, ydd), kp, kv)
    x = np.array([0.1, -0.3])
    # u = k_pos (y - q) + k_vel (yd - qd) at step 1 (exact arithmetic of the law)
    assert pd.act(x, 1)[0] == 3.0 * (1.0 - 0.1) + 2.0 * (0.4 + 0.3)
    with pytest.raises(ConfigError, match=r"^feedforward needs desired accelerations "
                                          r"\(trajectory\.ydd\)$"):
        AccelerationPD(DesiredTrajectory(y, yd), kp, kv, feedforward=True)


def test_policy_steps_and_copies_of_start_velocity_and_tracker() -> None:
    """At least one step; the copies keep ``start_yd`` and a custom tracker (seed 7)."""
    rng = np.random.default_rng(7)
    params = DmpParameters(rng.normal(size=(2, 10)) * 20, np.array([30.0, 40.0]),
                           np.array([5.0, 6.0]))
    # duration / dt = 0.5 / 0.4 rounds to 1 step; 0.5 / 1.0 to 0, raised to 1
    for dt in (0.4, 1.0):
        assert DmpPolicy(CFG, params, [0.0, 0.5], [1.0, -1.0], dt).desired.y.shape == (2, 2)
    seen: list[Any] = []

    def tracker(traj: Any, k_pos: Any, k_vel: Any) -> Any:
        seen.append(traj)
        return DmpPolicy(CFG, params, [0.0, 0.5], [1.0, -1.0], 0.01).tracker

    pol = DmpPolicy(CFG, params, [0.0, 0.5], [1.0, -1.0], 0.01, start_yd=[1.5, -2.0],
                    tracker=tracker)
    for copy in (pol.with_goal([2.0, 0.0]), pol.with_start([0.3, 0.1])):
        np.testing.assert_array_equal(copy.desired.yd[0], [1.5, -2.0])
    assert len(seen) == 3  # the policy and its two copies built their trackers with it
    other = DmpParameters(np.zeros((2, 9)), np.zeros(2), np.zeros(2))
    with pytest.raises(ShapeError, match=r"^parameters\.weights must have shape \(2, 10\), got "
                                         r"shape \(2, 9\)$"):
        DmpPolicy(CFG, other, [0.0, 0.5], [1.0, -1.0], 0.01)


@pytest.mark.parametrize("form", ["schaal", "pastor"])
def test_infinite_amplitude_is_named_without_warnings(form: str) -> None:
    """``g - y0`` overflowing to inf (finite ``g``, ``y0``) names the amplitude, not the weights.

    Zero weights in the schaal form give ``0 * inf = NaN`` in the drive (an "invalid" operation
    that must not warn first); the pastor form's ``-alpha_z beta_z (g - y0) s`` is ``-inf``;
    the unscaled form (tau = 0.1 s) names weights of 1e308 (``f / tau^2`` overflows) instead.
    Exact: no tolerance, no randomness.
    """
    import warnings

    cfg = dataclasses.replace(CFG, form=form)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ConfigError, match=r"^the DMP's forcing term overflows: its "
                                              r"amplitude g - y0 \(largest inf\) is too large "
                                              r"for double precision$"):
            dmp_rollout(np.zeros((1, 10)), [-1e308], [1e308], cfg, 0.01, 5)
        # the unscaled form does not use the amplitude: there only the weights can overflow
        unscaled = dataclasses.replace(CFG, form="schaal-unscaled")
        with pytest.raises(ConfigError, match=r"^the DMP's forcing term overflows: its weights "
                                              r"\(largest 1e\+308\) are too large for double "
                                              r"precision$"):
            dmp_rollout(np.full((1, 10), 1e308), [-1e308], [1e308], unscaled, 0.01, 5)


def test_a_goal_or_weight_noise_near_the_float_range_diverges_without_warnings() -> None:
    """``alpha_z beta_z g / tau^2`` (180 g here) and the noise term overflowed with numpy's
    RuntimeWarning before our DivergenceError (session 10); with warnings as errors both now
    raise only the DivergenceError, on both integrators. Exact: no tolerance, no randomness."""
    import warnings

    unscaled = dataclasses.replace(CFG, form="schaal-unscaled")
    msg = (r"^DMP integration diverged at step 0 \(t = 0 s\): reduce dt \(got 0\.01 s, {m}, 1 "
           r"substeps\) or the weights$")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for method in ("euler", "rk4"):
            with pytest.raises(DivergenceError, match=msg.format(m=method)):
                dmp_rollout(np.zeros((1, 10)), [0.0], [1e306], unscaled, 0.01, 5, method=method)
        with pytest.raises(DivergenceError, match=msg.format(m="euler")):
            dmp_rollout(np.zeros((1, 10)), [0.0], [1.0], CFG, 0.01, 5,
                        weight_noise=np.full((5, 1, 10), 1e308))
