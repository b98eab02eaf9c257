"""Time-varying synergies as a parametrized primitive w = [c, tau] (ch. 5.2.4)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.core.protocols import Policy
from ocskills.movement.synergies.primitive import SynergyPrimitive
from ocskills.movement.synergies.time_varying import time_varying_activation

K, D, L, N = 3, 4, 7, 30


def _waveforms(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.1, 1.0, (K, D, L))


def test_integer_shifts_equal_the_synthesis() -> None:
    W = _waveforms()
    c = np.array([0.5, 1.0, 2.0])
    shifts = np.array([-3, 10, 27])  # cut at the start, inside, cut at the end
    prim = SynergyPrimitive(W, c, shifts, N)
    expected = time_varying_activation(W, c, shifts, N).T
    np.testing.assert_allclose(prim.activation(), expected, atol=1e-14)


def test_fractional_shifts_interpolate_linearly_and_continuously() -> None:
    W = _waveforms(1)
    c = np.array([1.0, 0.7, 1.3])
    base = np.array([-6.0, 4.0, 22.0])  # includes a synergy entering at the episode start
    a0 = SynergyPrimitive(W, c, base, N).activation()
    a1 = SynergyPrimitive(W, c, base + 1.0, N).activation()
    for frac in (0.25, 0.5, 0.9):
        a = SynergyPrimitive(W, c, base + frac, N).activation()
        np.testing.assert_allclose(a, (1 - frac) * a0 + frac * a1, atol=1e-12)  # tolerance 1e-12
    # continuous in a shift across the window's ends: a tiny shift changes a(t) only a little
    eps = 1e-7
    for s in (-5.0, 0.0, 22.0, 23.0):  # integer shifts: window ends cross samples
        lo = SynergyPrimitive(W, c, np.array([s - eps, 4.0, 22.0]), N).activation()
        hi = SynergyPrimitive(W, c, np.array([s + eps, 4.0, 22.0]), N).activation()
        assert np.max(np.abs(hi - lo)) < 1e-5  # Lipschitz: max |dW| * 2 eps


def test_vector_round_trip_bounds_and_policy() -> None:
    W = _waveforms(2)
    prim = SynergyPrimitive(W, np.array([1.0, 2.0, 0.0]), np.array([0.0, 5.5, -2.0]), N,
                            coefficient_upper=3.0)
    w = prim.to_vector()
    assert w.shape == (prim.n_params,) == (2 * K,)
    lo, hi = prim.bounds
    np.testing.assert_array_equal(lo, [0, 0, 0, -(L - 1), -(L - 1), -(L - 1)])
    np.testing.assert_array_equal(hi, [3, 3, 3, N - 1, N - 1, N - 1])
    again = prim.from_vector(w)
    np.testing.assert_array_equal(again.to_vector(), w)
    np.testing.assert_array_equal(again.activation(), prim.activation())
    assert isinstance(prim, Policy)
    np.testing.assert_array_equal(prim.act(np.zeros(5), 3), prim.activation()[3])
    np.testing.assert_array_equal(prim.act(np.zeros(5), N + 4), np.zeros(D))  # past the episode
    # a synergy still active in the last sample: past the episode the primitive is silent
    # (not holding that last sample)
    late = SynergyPrimitive(W, np.array([1.0, 1.0, 1.0]), np.array([0.0, 5.0, N - 3.0]), N)
    assert np.all(late.activation()[-1] > 0.0)
    np.testing.assert_array_equal(late.act(np.zeros(5), N), np.zeros(D))
    np.testing.assert_array_equal(late.act(np.zeros(5), N + 4), np.zeros(D))


def test_bad_inputs_raise_package_errors() -> None:
    W = _waveforms(3)
    prim = SynergyPrimitive(W, np.ones(K), np.zeros(K), N)
    with pytest.raises(BoundsError, match="outside its bounds"):
        prim.from_vector([1.0, -0.1, 1.0, 0.0, 0.0, 0.0])  # negative scaling
    with pytest.raises(BoundsError,
                       match=r"synergy primitive parameters\[4\] = 30 lies outside its bounds"):
        prim.from_vector([1.0, 1.0, 1.0, 0.0, float(N), 0.0])  # shift past the episode
    with pytest.raises(ShapeError, match=r"w must have shape \(6,\), got shape \(3,\)"):
        prim.from_vector(np.zeros(K))
    with pytest.raises(NonFiniteError,
                       match=r"w must be finite \(no NaN or inf\), found non-finite entries at"):
        prim.from_vector([1.0, 1.0, 1.0, 0.0, np.nan, 0.0])
    with pytest.raises(BoundsError, match="non-negative"):
        SynergyPrimitive(-W, np.ones(K), np.zeros(K), N)
    with pytest.raises(ShapeError, match=r"coefficients must have shape \(3,\), got shape \(4,\)"):
        SynergyPrimitive(W, np.ones(K + 1), np.zeros(K), N)
    with pytest.raises(ConfigError, match=r"n_samples must be a positive integer, got 0"):
        SynergyPrimitive(W, np.ones(K), np.zeros(K), 0)
    with pytest.raises(BoundsError,
                       match=r"coefficient_upper must be a finite positive bound, got 0\.0"):
        SynergyPrimitive(W, np.ones(K), np.zeros(K), N, coefficient_upper=0.0)
    with pytest.raises(ConfigError, match=r"time step must be a non-negative integer, got -1"):
        prim.act(np.zeros(2), -1)


def test_validation_boundaries_and_stored_types() -> None:
    """Valid edge cases are accepted, each invalid one names itself; inputs are stored as arrays.

    Kills the mutants of ``make mutation`` that shift a bound (``n < 1``, ``c_max > 0``,
    ``W >= 0``, ``t >= 0``) or drop a conversion (README "Development").
    """
    W = _waveforms(4)
    # boundaries that are valid: K = D = L = 1, a zero in W, N = 1, c_max < 1, t = 0
    one = SynergyPrimitive(np.full((1, 1, 1), 0.5), np.array([0.4]), np.array([0.0]), 1,
                           coefficient_upper=0.5)
    np.testing.assert_array_equal(one.activation(), [[0.2]])
    W0 = W.copy()
    W0[0, 0, 0] = 0.0
    prim = SynergyPrimitive(W0.tolist(), [1.0, 0.5, 0.0], [0, 5, -2],  # type: ignore[arg-type]
                            np.int64(N), coefficient_upper=3.0)  # type: ignore[arg-type]
    np.testing.assert_array_equal(prim.act(np.zeros(2), 0), prim.activation()[0])
    for name in ("W", "coefficients", "shifts"):  # lists become float arrays
        value = getattr(prim, name)
        assert isinstance(value, np.ndarray) and value.dtype == np.float64, name
    assert type(prim.n_samples) is int
    # a copy keeps the bound c_max
    again = prim.from_vector(prim.to_vector())
    assert again.coefficient_upper == 3.0
    np.testing.assert_array_equal(again.bounds[1], prim.bounds[1])
    # invalid input, each with its message
    with pytest.raises(ShapeError,
                       match=r"^W must have shape \(any, any, any\), got shape \(4, 7\)"):
        SynergyPrimitive(W[0], np.ones(K), np.zeros(K), N)
    with pytest.raises(ShapeError,
                       match=r"^W must have shape \(any, any, any\), got shape \(0, 4, 7\)"):
        SynergyPrimitive(W[:0], np.ones(0), np.zeros(0), N)
    with pytest.raises(BoundsError, match=r"^time-varying synergies W must be non-negative$"):
        SynergyPrimitive(-W, np.ones(K), np.zeros(K), N)
    for bad in (True, 2.5):
        with pytest.raises(ConfigError, match=r"n_samples must be a positive integer, got"):
            SynergyPrimitive(W, np.ones(K), np.zeros(K), bad)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^shifts must have shape \(3,\), got shape \(2,\)"):
        SynergyPrimitive(W, np.ones(K), np.zeros(K - 1), N)
    with pytest.raises(BoundsError, match=r"^synergy primitive parameters\[0\] = 11 lies outside"):
        SynergyPrimitive(W, np.array([11.0, 1.0, 1.0]), np.zeros(K), N)
    for t in (True, 1.5):
        with pytest.raises(ConfigError, match=r"time step must be a non-negative integer, got"):
            prim.act(np.zeros(2), t)  # type: ignore[arg-type]
