"""Validation of solver options: one check per kind of field, and replacing fields by name.

Each check raises :class:`~ocskills.core.exceptions.ConfigError` whose message names the
options class, the field, the value received and the valid range, e.g.
``"ILQGOptions.max_iter must be an integer >= 1, got 2.5"``. The checks are meant for the
``__post_init__`` of frozen options dataclasses (``owner`` is the dataclass instance).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeGuard, TypeVar

import numpy as np

from ocskills.core.exceptions import ConfigError, UnknownNameError

OptionsT = TypeVar("OptionsT")


def _label(owner: object, name: str) -> str:
    return f"{type(owner).__name__}.{name}"


def is_real(value: object) -> TypeGuard[int | float | np.integer | np.floating]:
    """Whether ``value`` is a real number (int or float, numpy scalars included, not bool)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def check_integer(owner: object, name: str, minimum: int) -> None:
    """Check that the field ``name`` of ``owner`` is an integer ``>= minimum`` (not a bool).

    Raises
    ------
    ConfigError
        ``"{Class}.{name} must be an integer >= {minimum}, got {value!r}"``.
    """
    value = getattr(owner, name)
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if not ok or value < minimum:
        raise ConfigError(f"{_label(owner, name)} must be an integer >= {minimum}, "
                          f"got {value!r}")


def check_real(
    owner: object,
    name: str,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Check that the field ``name`` of ``owner`` is a finite real number in a range.

    Parameters
    ----------
    owner : object
        The options instance.
    name : str
        Field name.
    low, high : float
        Range; infinite ends mean unbounded (the value must be finite in any case).
    low_open, high_open : bool
        Exclude the end points.

    Raises
    ------
    ConfigError
        ``"{Class}.{name} must be a finite number in {range}, got {value!r}"``.
    """
    value = getattr(owner, name)
    ok = is_real(value) and math.isfinite(float(value))
    if ok:
        v = float(value)
        ok = (v > low if low_open else v >= low) and (v < high if high_open else v <= high)
    if not ok:
        left = "(" if low_open or low == -math.inf else "["
        right = ")" if high_open or high == math.inf else "]"
        raise ConfigError(f"{_label(owner, name)} must be a finite number in "
                          f"{left}{low:g}, {high:g}{right}, got {value!r}")


def check_flag(owner: object, name: str) -> None:
    """Check that the field ``name`` of ``owner`` is a ``bool``.

    Raises
    ------
    ConfigError
        ``"{Class}.{name} must be True or False, got {value!r}"``.
    """
    value = getattr(owner, name)
    if not isinstance(value, bool | np.bool_):
        raise ConfigError(f"{_label(owner, name)} must be True or False, got {value!r}")


def check_choice(owner: object, name: str, valid: tuple[str, ...]) -> None:
    """Check that the field ``name`` of ``owner`` is one of the strings ``valid``.

    Raises
    ------
    ConfigError
        ``"{Class}.{name} must be one of (...), got {value!r}"``.
    """
    value = getattr(owner, name)
    if not (isinstance(value, str) and value in valid):
        raise ConfigError(f"{_label(owner, name)} must be one of {valid}, got {value!r}")


def check_numbers(owner: object, name: str, sign: str | None = None, min_ndim: int = 0) -> None:
    """Check a field that is a number or an array of numbers; arrays are stored as float64.

    Parameters
    ----------
    owner : object
        The (frozen) options instance; an array value is replaced by its float64 copy.
    name : str
        Field name.
    sign : {">", ">="} or None
        Entries must be ``> 0`` or ``>= 0``; None: finite only (e.g. a covariance matrix, whose
        definiteness the solver checks).
    min_ndim : int
        Smallest number of dimensions (0 accepts a number, 2 asks for a matrix).

    Raises
    ------
    ConfigError
        ``"{Class}.{name} must be ... finite ..., got {value!r}"``.
    """
    value = getattr(owner, name)
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.array(np.nan)
    scalar = is_real(value) and min_ndim == 0
    ok = (scalar or arr.ndim >= max(min_ndim, 1)) and bool(np.all(np.isfinite(arr)))
    if ok and sign is not None:
        ok = bool(np.all(arr > 0)) if sign == ">" else bool(np.all(arr >= 0))
    if not ok:
        kind = "a number or an array of numbers" if min_ndim == 0 else (
            f"an array of at least {min_ndim} dimensions")
        what = "finite" if sign is None else f"finite and {sign} 0"
        raise ConfigError(f"{_label(owner, name)} must be {kind}, {what}, got {value!r}")
    if not scalar:
        object.__setattr__(owner, name, arr)


def replace_options(options: OptionsT, changes: Mapping[str, Any]) -> OptionsT:
    """``dataclasses.replace(options, **changes)``, naming an unknown field instead of TypeError.

    Parameters
    ----------
    options : dataclass instance
        Frozen options to start from.
    changes : mapping of str to value
        New field values (validated by the options' ``__post_init__``).

    Raises
    ------
    UnknownNameError
        A key is not a field of the options (a :class:`ConfigError`); the message lists the
        valid fields.
    ConfigError
        A new value is not valid.
    """
    names = {f.name for f in dataclasses.fields(options)}  # type: ignore[arg-type]
    for key in changes:
        if key not in names:
            raise UnknownNameError(f"{type(options).__name__} field", str(key), names)
    return dataclasses.replace(options, **dict(changes))  # type: ignore[type-var]
