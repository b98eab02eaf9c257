"""One shape- and value-check helper used at every public boundary."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray


def check_array(
    name: str,
    value: ArrayLike,
    shape: Sequence[int | None] | None = None,
    *,
    finite: bool = True,
    ndim: int | None = None,
) -> FloatArray:
    """Convert ``value`` to a float64 array and validate its shape and entries.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : array_like
        The input.
    shape : sequence of int or None, optional
        Expected shape; ``None`` entries accept any size. Scalars are accepted where
        ``shape == (1,)`` and promoted.
    finite : bool
        Reject NaN and inf entries.
    ndim : int, optional
        Expected number of dimensions when the exact shape is not known.

    Returns
    -------
    ndarray
        A float64 copy-free view where possible.

    Raises
    ------
    ShapeError
        Wrong shape or number of dimensions, or not numeric.
    NonFiniteError
        NaN or inf entries while ``finite`` is set.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        arr = value  # the common case: what np.asarray would return
    else:
        arr = _as_float_array(name, value, shape if shape is not None else
                              (None if ndim is None else (None,) * ndim))
    if shape is not None:
        expected = tuple(shape)
        if arr.ndim == 0 and expected == (1,):
            arr = arr.reshape(1)
        if arr.ndim != len(expected) or any(
            e is not None and e != a for e, a in zip(expected, arr.shape, strict=False)
        ):
            raise ShapeError(name, expected, arr.shape)
    elif ndim is not None and arr.ndim != ndim:
        raise ShapeError(name, (None,) * ndim, arr.shape)
    if finite and not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr))
        raise NonFiniteError(name, bad.tolist())
    return arr


def broadcast_vector(name: str, value: ArrayLike, size: int, *, finite: bool = True
                     ) -> FloatArray:
    """``value`` (a scalar, one entry or ``size`` entries) broadcast to a vector (size,).

    Raises
    ------
    ShapeError
        Not numeric, more than one dimension, or neither 1 nor ``size`` entries.
    NonFiniteError
        NaN or inf entries while ``finite`` is set.
    """
    arr = check_array(name, value, finite=finite)
    if arr.ndim > 1 or arr.size not in (1, size):
        raise ShapeError(name, (size,), arr.shape)
    return np.broadcast_to(arr, (size,))


def _as_float_array(name: str, value: ArrayLike,
                    shape: Sequence[int | None] | None) -> FloatArray:
    """``np.asarray(value, float64)``; :class:`ShapeError` for text, complex or non-numeric input.

    numpy casts a complex array to its real part (with a warning only) and parses ``"0.01"`` as a
    number; neither is a real number here.
    """
    shown = repr(value)
    shown = f"{type(value).__name__} {shown if len(shown) <= 40 else shown[:37] + '...'}"
    try:
        if holds_text(value):
            raise TypeError("text is not a number")
        arr = np.asarray(value)
        if arr.dtype.kind != "c":
            return np.asarray(arr, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(name, shape, (), shown) from exc
    raise ShapeError(name, shape, (), f"complex values ({shown})")


def holds_text(value: object) -> bool:
    """Whether ``value`` is text or holds text (strings, bytes, arrays or lists of them)."""
    if isinstance(value, str | bytes):
        return True
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "US":
            return True
        return value.dtype.kind == "O" and any(isinstance(v, str | bytes) for v in value.flat)
    if isinstance(value, list | tuple):
        return any(holds_text(v) for v in value)
    return False


def per_step_matrices(name: str, value: ArrayLike, steps: int, n: int) -> FloatArray:
    """A square matrix ``(n, n)`` repeated over ``steps``, or a given stack ``(steps, n, n)``.

    Returns a writable float64 copy; raises :class:`ShapeError` / :class:`NonFiniteError`.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 2:
        arr = np.broadcast_to(check_array(name, arr, (n, n)), (steps, n, n))
    return check_array(name, arr, (steps, n, n)).copy()


def check_weights(name: str, value: ArrayLike, n: int) -> FloatArray:
    """Per-sample weights ``u`` (n,) of a weighted fit: finite, ``u_i >= 0``, ``sum u > 0``.

    Raises
    ------
    ShapeError, NonFiniteError
        Not shape (n,), or non-finite entries.
    ConfigError
        A negative weight, or all weights 0.
    """
    u = check_array(name, value, (n,))
    if np.any(u < 0) or not np.sum(u) > 0:
        raise ConfigError(f"{name} must be >= 0 with a positive sum")
    return u


def check_bounds(name: str, lower: ArrayLike, upper: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Validate a box ``lower <= upper`` (entries may be infinite).

    Raises
    ------
    BoundsError
        If any ``lower[i] > upper[i]`` or an entry is NaN.
    ShapeError
        If the two bounds differ in shape.
    """
    lo = np.atleast_1d(np.asarray(lower, dtype=np.float64))
    hi = np.atleast_1d(np.asarray(upper, dtype=np.float64))
    if lo.shape != hi.shape:
        raise ShapeError(f"{name} upper bound", lo.shape, hi.shape)
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise BoundsError(f"{name} bounds must not be NaN")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise BoundsError(
            f"{name}: lower bound {lo[i]:g} > upper bound {hi[i]:g} at index {i}; "
            "each lower bound must not exceed its upper bound"
        )
    return lo, hi


def check_in_bounds(name: str, value: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> FloatArray:
    """Validate that a finite vector lies inside ``[lower, upper]``.

    Raises
    ------
    BoundsError
        If an entry lies outside its bounds; the message names the first one.
    """
    lo, hi = check_bounds(name, lower, upper)
    x = check_array(name, value, lo.shape)
    bad = np.flatnonzero((x < lo) | (x > hi))
    if bad.size:
        i = int(bad[0])
        raise BoundsError(
            f"{name}[{i}] = {x[i]:g} lies outside its bounds [{lo[i]:g}, {hi[i]:g}]"
        )
    return x
