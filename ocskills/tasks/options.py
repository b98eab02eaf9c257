"""Validation of task options: the checks that every task's ``__post_init__`` shares.

Each check raises :class:`~ocskills.core.exceptions.ConfigError` naming the option, the value
and what would be valid; the ones that return something return the validated value in the form
the task stores (an ``int`` number of steps, a ``(lower, upper)`` pair of floats).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.options import is_real

#: Tolerance [steps] within which ``duration / dt`` counts as a whole number of steps.
STEP_TOLERANCE = 1e-9


def _label(owner: object) -> str:
    name = getattr(owner, "name", "")
    return str(name) if name else type(owner).__name__


def check_nonnegative(owner: object, *keys: str) -> None:
    """Check that the options ``keys`` of ``owner`` (weights, noise, costs) are finite and >= 0.

    Raises
    ------
    ConfigError
        ``"{task name}: {key} must be >= 0, got {value}"`` for the first bad option.
    """
    for key in keys:
        val = getattr(owner, key)
        if not (is_real(val) and np.isfinite(val) and val >= 0):
            raise ConfigError(f"{_label(owner)}: {key} must be >= 0, got {val!r}")


def check_positive(owner: object, *keys: str) -> None:
    """Check that the options ``keys`` of ``owner`` (time steps, limits, radii) are finite, > 0.

    Raises
    ------
    ConfigError
        ``"{task name}: {key} must be positive and finite, got {value}"``.
    """
    for key in keys:
        val = getattr(owner, key)
        if not (is_real(val) and np.isfinite(val) and val > 0):
            raise ConfigError(f"{_label(owner)}: {key} must be positive and finite, got {val!r}")


def check_steps(name: str, value: Any) -> int:
    """A positive whole number (of steps, substeps, checks), returned as ``int``.

    Whole floats (``150.0``) are accepted; booleans are not.

    Raises
    ------
    ConfigError
        If ``value`` is not a whole number >= 1.
    """
    whole = is_real(value) and math.isfinite(value) and float(value).is_integer()
    if not whole or value < 1:
        raise ConfigError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def duration_steps(name: str, duration: object, dt: object) -> int:
    """Number of steps ``duration / dt`` of a duration [s] that is a positive multiple of ``dt``.

    ``duration / dt`` must lie within :data:`STEP_TOLERANCE` of a whole number ``>= 1``.

    Raises
    ------
    ConfigError
        If ``dt`` is not a positive finite time step, or ``duration`` is not a positive
        multiple of it.
    """
    if not (is_real(dt) and np.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be a positive finite time step [s], got {dt!r}")
    if not (is_real(duration) and np.isfinite(duration) and duration > 0):
        raise ConfigError(f"{name} ({duration!r} s) must be a positive multiple of dt ({dt} s)")
    steps = float(duration) / float(dt)
    if abs(steps - round(steps)) > STEP_TOLERANCE or round(steps) < 1:
        raise ConfigError(f"{name} ({duration} s) must be a positive multiple of dt ({dt} s)")
    return int(round(steps))


def check_interval(name: str, interval: Any) -> tuple[float, float]:
    """A finite ``(lower, upper)`` pair with ``lower <= upper``, as floats.

    Raises
    ------
    ConfigError
        If ``interval`` is not two finite numbers in increasing order.
    """
    try:
        lo, hi = (float(v) for v in interval)
    except (TypeError, ValueError):
        raise ConfigError(
            f"{name} must be a pair (lower, upper) of numbers, got {interval!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ConfigError(f"{name} must be finite with lower <= upper, got {interval!r}")
    return lo, hi
