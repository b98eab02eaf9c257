"""DMP canonical system, basis, forcing term, transformation system and integration."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError, OcskillsError, ShapeError
from ocskills.movement import (
    BALANCE_DMP_CONFIG,
    DMP_FORMS,
    VIAPOINT_DMP_CONFIG,
    DmpConfig,
    basis_functions,
    dmp_rollout,
    dmp_step,
    forcing_features,
    forcing_term,
    phase,
)
from ocskills.movement.dmp.euler_kernel import euler_rollout
from ocskills.movement.dmp.primitive import acceleration, drive

CFG = VIAPOINT_DMP_CONFIG


def test_thesis_tables() -> None:
    # Table 8.2 and Table 8.5, exactly
    assert (CFG.n_basis, CFG.alpha_s, CFG.alpha_z, CFG.beta_z, CFG.tau) == (10, 1, 2, 0.9, 0.1)
    b = BALANCE_DMP_CONFIG
    assert (b.n_basis, b.alpha_s, b.alpha_z, b.beta_z, b.tau) == (10, 1, 5, 5, 1)
    assert CFG.form == "pastor" and b.form == "pastor"  # the thesis used Pastor et al. 2009


def test_phase_solves_canonical_system() -> None:
    t = np.linspace(0.0, 0.5, 51)
    s = phase(t, CFG.alpha_s, CFG.tau)
    eps = 1e-6
    sd = (phase(t + eps, CFG.alpha_s, CFG.tau) - phase(t - eps, CFG.alpha_s, CFG.tau)) / (2 * eps)
    # tau sd = -alpha_s s, central differences: tolerance 1e-7 (truncation ~ eps^2 s''')
    np.testing.assert_allclose(CFG.tau * sd, -CFG.alpha_s * s, atol=1e-7)
    assert s[0] == 1.0


def test_centers_and_widths() -> None:
    s_end = np.exp(-CFG.alpha_s * CFG.duration / CFG.tau)
    c = CFG.centers
    # equally spaced in phase over [s(T), 1] (thesis), exact to 1e-12
    np.testing.assert_allclose(np.diff(c), np.full(9, (s_end - 1) / 9), atol=1e-12)
    np.testing.assert_allclose(CFG.widths, np.full(10, (1 - s_end) / 9 / np.sqrt(2)), rtol=1e-12)
    ct = dataclasses.replace(CFG, spacing="time").centers
    # equally spaced in time: log(c) equally spaced
    np.testing.assert_allclose(np.diff(np.log(ct)), np.full(9, np.log(s_end) / 9), rtol=1e-12)
    one = dataclasses.replace(CFG, n_basis=1)
    assert one.centers.shape == (1,) and one.widths[0] > 0


def test_forcing_term_matches_thesis_formula() -> None:
    rng = np.random.default_rng(0)
    w = rng.normal(size=(3, CFG.n_basis)) * 30
    c, sig = CFG.centers, CFG.widths
    for s in rng.uniform(0.0, 1.0, size=20):
        psi = np.exp(-0.5 * (s - c) ** 2 / sig**2)
        expected = (psi * s) @ w.T / psi.sum()  # f(s) = sum psi_i w_i s / sum psi_i
        # tolerance 1e-12 relative: same formula, different but stable evaluation
        np.testing.assert_allclose(forcing_term(s, w, c, sig), expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(forcing_features(s, c, sig).sum(), s, rtol=1e-12)
        np.testing.assert_allclose(basis_functions(s, c, sig), psi, rtol=1e-12)


def test_forcing_features_finite_far_from_centers() -> None:
    cfg = dataclasses.replace(CFG, n_basis=30)
    phi = forcing_features(np.array([0.0, 1e-30, 5.0]), cfg.centers, cfg.widths)
    assert np.all(np.isfinite(phi))
    np.testing.assert_allclose(phi.sum(axis=-1), [0.0, 1e-30, 5.0], rtol=1e-12)


@pytest.mark.parametrize("form", DMP_FORMS)
def test_transformation_system_equations(form: str) -> None:
    cfg = dataclasses.replace(CFG, form=form)
    rng = np.random.default_rng(1)
    w = rng.normal(size=(4, cfg.n_basis)) * 50
    y0, g, y, yd = (rng.normal(size=4) for _ in range(4))
    t = 0.137
    s = phase(t, cfg.alpha_s, cfg.tau)
    f = forcing_term(s, w, cfg.centers, cfg.widths)
    az, bz, tau = cfg.alpha_z, cfg.beta_z, cfg.tau
    z = tau * yd
    if form == "pastor":  # thesis appendix of ch. 8
        zd = az * bz * (g - y) - az * z - az * bz * (g - y0) * s + f
    elif form == "schaal":
        zd = az * (bz * (g - y) - z) + (g - y0) * f
    else:  # thesis ch. 5.2.1
        zd = az * (bz * (g - y) - z) + f
    got = acceleration(y, yd, g, drive(t, y0, g, w, cfg), cfg)
    np.testing.assert_allclose(got, zd / tau / tau, rtol=1e-12)  # ydd = zd / tau, tau yd = z


@pytest.mark.parametrize("form", DMP_FORMS)
def test_converges_to_goal(form: str) -> None:
    cfg = dataclasses.replace(CFG, form=form)
    rng = np.random.default_rng(2)
    w = rng.uniform(-100, 100, size=(10, cfg.n_basis))  # the whole box of Table 8.3
    y0, g = rng.normal(size=10), rng.normal(size=10)
    tr = dmp_rollout(w, y0, g, cfg, 0.01, 300)  # 3 s = 30 tau: s = e^-30
    # goal reached to 1e-3, at rest to 1e-2 [1/s]
    np.testing.assert_allclose(tr.y[-1], g, atol=1e-3)
    np.testing.assert_allclose(tr.yd[-1], 0.0, atol=1e-2)
    np.testing.assert_allclose(tr.y[0], y0, atol=0)


def test_balance_constants_converge() -> None:
    w = np.random.default_rng(3).uniform(-100, 100, size=(4, 10))
    tr = dmp_rollout(w, np.zeros(4), np.array([0.5, -0.2, 0.1, 0.0]), BALANCE_DMP_CONFIG,
                     0.01, 2000)  # 20 s = 20 tau
    np.testing.assert_allclose(tr.y[-1], [0.5, -0.2, 0.1, 0.0], atol=1e-3)


def test_euler_is_explicit_euler() -> None:
    rng = np.random.default_rng(4)
    w = rng.normal(size=(2, 10)) * 40
    tr = dmp_rollout(w, [0.0, 1.0], [1.0, -1.0], CFG, 0.01, 50)
    # y_{k+1} = y_k + dt yd_k, yd_{k+1} = yd_k + dt ydd_k exactly (1e-12)
    np.testing.assert_allclose(tr.y[1:], tr.y[:-1] + 0.01 * tr.yd[:-1], atol=1e-12)
    np.testing.assert_allclose(tr.yd[1:], tr.yd[:-1] + 0.01 * tr.ydd[:-1], atol=1e-10)


def test_compiled_euler_is_the_numpy_update_bit_for_bit() -> None:
    """The numba kernel against the numpy update it replaced (seed 6, 2 sub-steps)."""
    rng = np.random.default_rng(6)
    T, n, h = 30, 2, 0.005
    b = rng.normal(size=(2 * T, n)) * 50
    y0, yd0, g = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    ay = CFG.alpha_z * CFG.beta_z / CFG.tau**2
    av, gy = CFG.alpha_z / CFG.tau, ay * g
    y, yd = np.empty((T + 1, n)), np.empty((T + 1, n))
    y[0], yd[0] = y0, yd0
    euler_rollout(b, y0, yd0, gy, ay, av, h, 2, y, yd)
    cy, cv = y0.copy(), yd0.copy()
    for k in range(T):
        for j in range(2):
            cy, cv = cy + h * cv, cv + h * (gy - ay * cy - av * cv + b[2 * k + j])
        assert np.array_equal(y[k + 1], cy) and np.array_equal(yd[k + 1], cv), k


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_step_matches_rollout(method: str) -> None:
    rng = np.random.default_rng(5)
    w = rng.normal(size=(3, 10)) * 40
    y0, g = rng.normal(size=3), rng.normal(size=3)
    tr = dmp_rollout(w, y0, g, CFG, 0.01, 20, method=method, substeps=2)
    y, yd = y0, np.zeros(3)
    for k in range(20):
        y, yd = dmp_step(y, yd, k * 0.01, y0, g, w, CFG, 0.01, method=method, substeps=2)
    np.testing.assert_allclose(y, tr.y[-1], atol=1e-12)
    np.testing.assert_allclose(yd, tr.yd[-1], atol=1e-10)


def test_integration_accuracy_orders() -> None:
    rng = np.random.default_rng(6)
    w = rng.normal(size=(1, 10)) * 50
    ref = dmp_rollout(w, [0.0], [1.0], CFG, 0.01, 50, method="rk4", substeps=64).y
    err = [np.abs(dmp_rollout(w, [0.0], [1.0], CFG, 0.01, 50, substeps=n).y - ref).max()
           for n in (4, 16)]
    # Euler is first order: 4x finer sub-steps -> error / ~4 (accept 3 .. 5)
    assert 3.0 < err[0] / err[1] < 5.0, err
    rk = [np.abs(dmp_rollout(w, [0.0], [1.0], CFG, 0.01, 50, method="rk4", substeps=n).y
                 - ref).max() for n in (4, 8)]
    # RK4 is fourth order: 2x finer -> error / ~16 (accept > 10); and far below Euler's
    assert rk[0] / rk[1] > 10.0 and rk[0] < 1e-2 * err[1], rk


def test_vectorised_over_dofs() -> None:
    """A 10-D rollout equals ten 1-D ones (seed 7; timing is in benchmarks/bench_dmp.py)."""
    rng = np.random.default_rng(7)
    w = rng.normal(size=(10, 10)) * 50
    y0, g = rng.normal(size=10), rng.normal(size=10)
    tr = dmp_rollout(w, y0, g, CFG, 0.001, 500)
    for d in range(10):
        one = dmp_rollout(w[d:d + 1], y0[d:d + 1], g[d:d + 1], CFG, 0.001, 500)
        np.testing.assert_allclose(tr.y[:, d], one.y[:, 0], atol=1e-12)  # DoFs independent


def test_bad_inputs() -> None:
    w = np.zeros((2, 10))
    with pytest.raises(ShapeError, match=r"weights must have shape \(any, 10\)"):
        dmp_rollout(np.zeros((2, 9)), [0, 0], [1, 1], CFG, 0.01, 10)
    with pytest.raises(ShapeError, match="goal"):
        dmp_rollout(w, [0, 0], [1, 1, 1], CFG, 0.01, 10)
    with pytest.raises(NonFiniteError,
                       match=r"start must be finite \(no NaN or inf\), found non-finite entries"):
        dmp_rollout(w, [0, np.nan], [1, 1], CFG, 0.01, 10)
    with pytest.raises(ConfigError, match="dt"):
        dmp_rollout(w, [0, 0], [1, 1], CFG, 0.0, 10)
    with pytest.raises(ConfigError, match="n_steps"):
        dmp_rollout(w, [0, 0], [1, 1], CFG, 0.01, 0)
    with pytest.raises(ConfigError, match="integration method"):
        dmp_rollout(w, [0, 0], [1, 1], CFG, 0.01, 10, method="rk2")
    with pytest.raises(ConfigError, match="substeps"):
        dmp_step([0, 0], [0, 0], 0.0, [0, 0], [1, 1], w, CFG, 0.01, substeps=0)
    with pytest.raises(ConfigError, match="tau"):
        DmpConfig(tau=-1.0)
    with pytest.raises(ConfigError, match="valid forms"):
        DmpConfig(form="ijspeert")
    with pytest.raises(ConfigError, match="n_basis"):
        DmpConfig(n_basis=0)
    with pytest.raises(OcskillsError, match=r"unknown DMP basis spacing"):
        DmpConfig(spacing="log")


@pytest.mark.parametrize("form", DMP_FORMS)
def test_temporal_scaling(form: str) -> None:
    # tau -> c tau (with the basis spread over c T) plays the same movement c times slower:
    # y'(c t) = y(t). With Euler at dt' = c dt this holds step by step (1e-12).
    cfg = dataclasses.replace(CFG, form=form)
    slow = dataclasses.replace(cfg, tau=2.5 * cfg.tau, duration=2.5 * cfg.duration)
    w = np.random.default_rng(8).normal(size=(2, 10)) * 40
    a = dmp_rollout(w, [0.0, 1.0], [1.0, 0.0], cfg, 0.01, 50)
    b = dmp_rollout(w, [0.0, 1.0], [1.0, 0.0], slow, 0.025, 50)
    np.testing.assert_allclose(b.y, a.y, atol=1e-12)
    np.testing.assert_allclose(b.yd, a.yd / 2.5, atol=1e-10)
    np.testing.assert_allclose(b.s, a.s, rtol=1e-12)


@pytest.mark.parametrize(("form", "method", "substeps"),
                         [("pastor", "euler", 1), ("schaal", "rk4", 3), ("pastor", "rk4", 1)])
def test_step_based_weight_noise(form: str, method: str, substeps: int) -> None:
    cfg = dataclasses.replace(CFG, form=form)
    rng = np.random.default_rng(9)
    w = rng.normal(size=(2, 10)) * 30
    delta = rng.normal(size=(2, 10)) * 5
    y0, g = np.array([0.0, 0.3]), np.array([1.0, -0.4])
    # the same noise in every step = perturbed weights (1e-10)
    const = dmp_rollout(w, y0, g, cfg, 0.01, 40, method=method, substeps=substeps,
                        weight_noise=np.broadcast_to(delta, (40, 2, 10)))
    ref = dmp_rollout(w + delta, y0, g, cfg, 0.01, 40, method=method, substeps=substeps)
    np.testing.assert_allclose(const.y, ref.y, atol=1e-10)
    # (the last sample has no step after it, hence no noise)
    np.testing.assert_allclose(const.ydd[:-1], ref.ydd[:-1], rtol=1e-10, atol=1e-7)
    # noise in step 7 only: nothing changes before it; ydd[7] moves by a phi(s_7) eps / tau^2
    eps = np.zeros((40, 2, 10))
    eps[7] = delta
    one = dmp_rollout(w, y0, g, cfg, 0.01, 40, method=method, substeps=substeps,
                      weight_noise=eps)
    nom = dmp_rollout(w, y0, g, cfg, 0.01, 40, method=method, substeps=substeps)
    np.testing.assert_array_equal(one.y[:8], nom.y[:8])
    assert np.abs(one.y[9:] - nom.y[9:]).max() > 1e-6
    phi = forcing_features(nom.s[7], cfg.centers, cfg.widths)
    amp = g - y0 if form == "schaal" else 1.0
    np.testing.assert_allclose(one.ydd[7] - nom.ydd[7], amp * (delta @ phi) / cfg.tau**2,
                               rtol=1e-9, atol=1e-9)
    with pytest.raises(ShapeError, match="weight_noise"):
        dmp_rollout(w, y0, g, cfg, 0.01, 40, weight_noise=np.zeros((39, 2, 10)))


def test_dmp_refuses_sizes_and_values_it_cannot_integrate() -> None:
    from ocskills.core.exceptions import ConfigError, DivergenceError
    from ocskills.movement import DmpConfig, dmp_rollout
    from ocskills.movement.dmp.primitive import MAX_BASIS

    with pytest.raises(ConfigError, match=rf"n_basis must be an integer in \[1, {MAX_BASIS}\]"):
        DmpConfig(n_basis=100_000)
    cfg = DmpConfig(n_basis=10)
    with pytest.raises(ConfigError, match="forcing term overflows"):
        dmp_rollout(np.full((1, 10), 1e308), [0.0], [1.0], cfg, 0.01, 50)
    with pytest.raises(DivergenceError, match="DMP integration diverged at step"):
        dmp_rollout(np.zeros((1, 10)), [0.0], [1.0], cfg, 1e6, 50)
    ok = dmp_rollout(np.zeros((1, 10)), [0.0], [1.0], cfg, 0.01, 50)  # the usual case runs
    assert np.all(np.isfinite(ok.y))


def test_basis_of_one_and_two_functions_and_the_default_spacing() -> None:
    """K = 1: the center is the midpoint of ``[s(T), 1]`` (phase) or 1 (time), its width
    ``1 - s(T)``; K = 2: the two ends, width ``|c_2 - c_1| / sqrt(2)`` each (exact to 1e-15)."""
    from ocskills.movement.dmp.primitive import basis_centers, basis_widths

    s_end = np.exp(-CFG.alpha_s * CFG.duration / CFG.tau)
    one = basis_centers(1, CFG.alpha_s, CFG.tau, CFG.duration)  # default spacing: phase
    np.testing.assert_allclose(one, [0.5 * (1.0 + s_end)], rtol=1e-15)
    np.testing.assert_array_equal(basis_centers(1, CFG.alpha_s, CFG.tau, CFG.duration, "time"),
                                  [1.0])
    np.testing.assert_allclose(basis_widths(one, CFG.alpha_s, CFG.tau, CFG.duration),
                               [1.0 - s_end], rtol=1e-15)
    two = basis_centers(2, CFG.alpha_s, CFG.tau, CFG.duration)
    np.testing.assert_allclose(two, [1.0, s_end], rtol=1e-15)
    np.testing.assert_allclose(basis_widths(two, CFG.alpha_s, CFG.tau, CFG.duration),
                               np.full(2, (1.0 - s_end) / np.sqrt(2.0)), rtol=1e-15)
    np.testing.assert_array_equal(basis_centers(10, CFG.alpha_s, CFG.tau, CFG.duration),
                                  CFG.centers)


def test_config_checks_in_full_and_read_only_basis() -> None:
    """Sizes 1 and MAX_BASIS accepted; True, 2.0 and zero constants refused, each named."""
    from ocskills.movement.dmp.primitive import MAX_BASIS, basis_centers

    assert DmpConfig(n_basis=MAX_BASIS).n_basis == MAX_BASIS
    for n in (True, 2.0, 0):
        with pytest.raises(ConfigError, match=rf"^n_basis must be an integer in \[1, {MAX_BASIS}\]"
                                              rf", got {n!r}$"):
            DmpConfig(n_basis=n)  # type: ignore[arg-type]
    for key in ("alpha_s", "alpha_z", "beta_z", "tau", "duration"):
        with pytest.raises(ConfigError, match=rf"^DMP constant {key} must be a positive finite "
                                              r"number, got 0\.0$"):
            DmpConfig(**{key: 0.0})  # type: ignore[arg-type]
    message = r"^unknown DMP basis spacing 'log'; valid DMP basis spacing names: phase, time$"
    with pytest.raises(OcskillsError, match=message):
        DmpConfig(spacing="log")
    with pytest.raises(OcskillsError, match=message):
        basis_centers(10, 1.0, 0.1, 0.5, "log")
    cfg = DmpConfig()
    for a in (cfg.centers, cfg.widths):
        assert not a.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0.0
