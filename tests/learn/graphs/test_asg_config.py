"""``AsgConfig``'s checks (thesis ch. 3 options): each bound, each message in full.

Deterministic (no random numbers); the boundary values are exact, so no tolerance is needed.
"""

from __future__ import annotations

import re
from typing import Any

import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.graphs.config import AsgConfig

STEPS = ("n_successors", "successor_steps", "k_best", "refine_every", "max_episode_edges")
POSITIVE = ("theta_min", "connect_radius", "arrival_tolerance", "refine_theta",
            "selection_temperature", "resolution_time")
NONNEGATIVE = ("resolution_levels", "nodes_per_refinement")


def _config(key: str, value: Any) -> AsgConfig:
    options: dict[str, Any] = {key: value}
    return AsgConfig(**options)


def _raises(message: str, **options: Any) -> None:
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        AsgConfig(**options)


def test_gamma_bounds_are_open_at_zero_and_closed_at_one() -> None:
    """``gamma`` in (0, 1]: 1 and a tiny positive value pass, 0, -0.5 and 1 + 1e-12 fail."""
    assert AsgConfig(gamma=1.0).gamma == 1.0
    assert AsgConfig(gamma=1e-300).gamma == 1e-300
    for bad in (0.0, -0.5, 1.0 + 1e-12):
        _raises(f"gamma must lie in (0, 1], got {bad}", gamma=bad)


def test_epsilon_bounds_are_closed() -> None:
    """``epsilon`` in [0, 1]: both ends pass, just outside fails."""
    assert AsgConfig(epsilon=0.0).epsilon == 0.0
    assert AsgConfig(epsilon=1.0).epsilon == 1.0
    for bad in (-1e-12, 1.0 + 1e-12):
        _raises(f"epsilon must lie in [0, 1], got {bad}", epsilon=bad)


@pytest.mark.parametrize(("key", "valid"), [
    ("discount_mode", ("edge", "time")),
    ("greedy_edges", ("all", "experienced")),
    ("experience_update", ("last", "mean")),
])
def test_choices_accept_each_listed_value_and_name_them_in_the_error(
        key: str, valid: tuple[str, ...]) -> None:
    """Every listed choice passes; another string is refused with the list in the message."""
    for value in valid:
        assert getattr(_config(key, value), key) == value
    _raises(f"{key} must be one of {valid}, got 'XX'", **{key: "XX"})


@pytest.mark.parametrize("key", STEPS)
def test_step_counts_must_be_positive_integers(key: str) -> None:
    """1 passes; 0 and 1.5 fail with the option's name (``check_steps``)."""
    assert getattr(_config(key, 1), key) == 1
    for bad in (0, 1.5):
        _raises(f"{key} must be a positive integer, got {bad!r}", **{key: bad})


@pytest.mark.parametrize("key", POSITIVE)
def test_radii_and_times_must_be_positive(key: str) -> None:
    """A tiny positive value passes; 0 fails with the option's name."""
    assert getattr(_config(key, 1e-9), key) == 1e-9
    _raises(f"AsgConfig: {key} must be positive and finite, got 0", **{key: 0})


@pytest.mark.parametrize("key", NONNEGATIVE)
def test_counts_may_be_zero_but_not_negative(key: str) -> None:
    """0 passes; -1 fails with the option's name."""
    assert getattr(_config(key, 0), key) == 0
    _raises(f"AsgConfig: {key} must be >= 0, got -1", **{key: -1})


def test_defaults_pass_the_checks() -> None:
    """The documented defaults build (the checks do not reject them)."""
    cfg = AsgConfig()
    assert (cfg.gamma, cfg.epsilon, cfg.discount_mode) == (1.0, 0.1, "edge")
