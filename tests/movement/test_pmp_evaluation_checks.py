"""The affine-law evaluation's argument checks, each message in full, and its defaults.

Written against the mutation run of session 9 (docs/mutation/movement_dmp_splines_pmp.md).
System ``T = 4``, ``n_x = 3``, ``n_u = 2``; defaults compared exactly (same operations) or to
1e-12 relative where the compiled and the numpy paths differ by round-off (seed 3).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError
from ocskills.movement.pmp.evaluation import (
    AffineLawEvaluator,
    affine_policy_moments,
    affine_policy_rollout_costs,
    expected_affine_policy_cost,
    simulate_affine_policy,
)

T, NX, NU = 4, 3, 2


def _system() -> dict[str, Any]:
    rng = np.random.default_rng(3)
    return dict(A=np.eye(NX) + 0.1 * rng.standard_normal((T, NX, NX)),
                B=rng.standard_normal((T, NX, NU)), c=rng.standard_normal((T, NX)),
                K=0.3 * rng.standard_normal((T, NU, NX)), k=rng.standard_normal((T, NU)),
                x0=rng.standard_normal(NX))


def _weights() -> dict[str, Any]:
    rng = np.random.default_rng(4)
    return dict(state_weights=rng.uniform(0.0, 2.0, (T + 1, NX)),
                x_ref=rng.standard_normal((T + 1, NX)),
                control_weights=rng.uniform(0.1, 1.0, (T, NU)))


NOISE = np.zeros((1, T, NU))
CALLS: dict[str, Callable[..., Any]] = {
    "moments": lambda **a: affine_policy_moments(**a),
    "simulate": lambda **a: simulate_affine_policy(**a, noise=NOISE),
    "simulate numpy": lambda **a: simulate_affine_policy(**a, noise=NOISE, compiled=False),
    "expected": lambda **a: expected_affine_policy_cost(**a, **_weights()),
    "rollout costs": lambda **a: affine_policy_rollout_costs(**a, noise=NOISE, **_weights()),
}


@pytest.mark.parametrize("call", sorted(CALLS))
@pytest.mark.parametrize("key, value, message", [
    ("A", np.ones((NX, NX)), "A must have shape (any, any, any), got shape (3, 3)"),
    ("A", np.ones((T, NX, 2)), "A must have shape (4, 3, 3), got shape (4, 3, 2)"),
    ("B", np.ones((T, 2, NU)), "B must have shape (4, 3, any), got shape (4, 2, 2)"),
    ("B", np.ones((T + 1, NX, NU)), "B must have shape (4, 3, any), got shape (5, 3, 2)"),
    ("c", np.zeros((T, 2)), "c must have shape (4, 3), got shape (4, 2)"),
    ("K", np.zeros((T, NX, NX)), "K must have shape (4, 2, 3), got shape (4, 3, 3)"),
    ("k", np.zeros((T + 1, NU)), "k must have shape (4, 2), got shape (5, 2)"),
    ("x0", np.zeros(2), "x0 must have shape (3,), got shape (2,)"),
])
def test_system_checks_in_full(call: str, key: str, value: np.ndarray, message: str) -> None:
    with pytest.raises(ShapeError, match="^" + re.escape(message) + "$"):
        CALLS[call](**dict(_system(), **{key: value}))


@pytest.mark.parametrize("noise, shape", [
    (np.zeros((T, NU)), None), (np.zeros((1, T, 3)), (1, 4, 3)),
    (np.zeros((2, T + 1, NU)), (2, 5, 2)),
])
def test_noise_checks_in_full(noise: np.ndarray, shape: tuple[int, ...] | None) -> None:
    message = ("noise must have shape (any, any, any), got shape (4, 2)" if shape is None
               else f"noise must have shape (any, 4, 2), got shape {shape}")
    for compiled in (True, False):
        with pytest.raises(ShapeError, match="^" + re.escape(message) + "$"):
            simulate_affine_policy(**_system(), noise=noise, compiled=compiled)


@pytest.mark.parametrize("key, value, message", [
    ("state_weights", np.ones((T, NX)), "state_weights must have shape (5, 3), got shape (4, 3)"),
    ("x_ref", np.ones((T + 1, 2)), "x_ref must have shape (5, 3), got shape (5, 2)"),
    ("control_weights", np.ones((T + 1, NU)),
     "control_weights must have shape (4, 2), got shape (5, 2)"),
    ("control_weights", np.ones((T, 3)),
     "control_weights must have shape (4, 2), got shape (4, 3)"),
])
def test_weight_checks_in_full(key: str, value: np.ndarray, message: str) -> None:
    w = dict(_weights(), **{key: value})
    for compiled in (True, False):
        with pytest.raises(ShapeError, match="^" + re.escape(message) + "$"):
            expected_affine_policy_cost(**_system(), **w, compiled=compiled)
        with pytest.raises(ShapeError, match="^" + re.escape(message) + "$"):
            affine_policy_rollout_costs(**_system(), noise=NOISE, **w, compiled=compiled)


def test_no_offset_is_a_zero_offset_and_the_defaults_are_noise_free() -> None:
    s, w = _system(), _weights()
    zero = dict(s, c=np.zeros((T, NX)))
    none = dict(s, c=None)
    for a, b in zip(affine_policy_moments(**zero), affine_policy_moments(**none), strict=True):
        np.testing.assert_array_equal(a, b)
    for compiled in (True, False):
        np.testing.assert_array_equal(
            simulate_affine_policy(**zero, noise=NOISE, compiled=compiled)[0],
            simulate_affine_policy(**none, noise=NOISE, compiled=compiled)[0])
        assert (expected_affine_policy_cost(**zero, **w, compiled=compiled)
                == expected_affine_policy_cost(**none, **w, compiled=compiled))
    # control_std = 0 (default): zero covariances, cost = the noise-free roll-out's cost
    mu, S = affine_policy_moments(**s)
    np.testing.assert_array_equal(S, 0.0)
    X, _ = simulate_affine_policy(**s, noise=NOISE)
    np.testing.assert_allclose(mu, X[0], rtol=1e-12, atol=1e-12)
    costs, _ = affine_policy_rollout_costs(**s, noise=NOISE, **w)
    for compiled in (True, False):
        assert expected_affine_policy_cost(**s, **w, compiled=compiled) == pytest.approx(
            costs[0], rel=1e-12)
    # per-control std (n_u,) against the scalar: the same cost when both entries are equal
    assert expected_affine_policy_cost(**s, **w, control_std=[0.3, 0.3]) == pytest.approx(
        expected_affine_policy_cost(**s, **w, control_std=0.3), rel=1e-14)


@pytest.mark.parametrize("value, error, message", [
    ("0.3", ShapeError, "control_std must be numeric, got str '0.3'"),
    (np.ones(3), ShapeError, "control_std must have shape (2,), got shape (3,)"),
    (np.ones((1, 2)), ShapeError, "control_std must have shape (2,), got shape (1, 2)"),
    ([0.3, -0.1], ConfigError, "control_std must be >= 0, got [0.3, -0.1]"),
    ([0.3, np.nan], NonFiniteError, "control_std must be finite (no NaN or inf), found "
                                    "non-finite entries at flat indices [1]"),
])
def test_control_std_checked_in_full(value: Any, error: type[Exception], message: str) -> None:
    """Text (numpy would read "0.3" as 0.3), a wrong size (numpy's broadcast error before), a
    negative or NaN standard deviation: refused by all three entry points that take one."""
    s, w = _system(), _weights()
    match = "^" + re.escape(message)
    with pytest.raises(error, match=match):
        affine_policy_moments(**s, control_std=value)
    with pytest.raises(error, match=match):
        expected_affine_policy_cost(**s, **w, control_std=value)
    ev = AffineLawEvaluator(s["A"], s["B"], s["c"], s["x0"], **w)
    with pytest.raises(error, match=match):
        ev.expected_cost(s["K"], s["k"], control_std=value)
