"""Shared pieces of the Gaussian searches of ch. 9: a mean kept in unit-cube coordinates.

Every Gaussian search here (FD, PGPE, CEM; REINFORCE, GPOMDP, eNAC, PoWER) keeps the mean
``u`` of its search distribution in the unit cube of the :class:`BoxSpace` (``w =
lower + u (upper - lower)``), so that one exploration rate ``sigma`` fits all parameters, as for
CMA-ES (Tables 8.3, 8.4, 8.7).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["UnitMean", "check_positive", "check_rate", "initial_unit_mean", "noise_inside"]


class UnitMean:
    """Mixin of a search whose mean ``_u`` (dim,) is kept in unit-cube coordinates.

    Supplies ``_mean`` (the mean in parameter units) and the ``u`` part of ``_get_state`` /
    ``_set_state``; a search with more state extends these with ``super()``.
    """

    space: BoxSpace
    _u: FloatArray

    def _mean(self) -> FloatArray:
        return self.space.from_unit(self._u)

    def _get_state(self) -> dict[str, Any]:
        return {"u": self._u.copy()}

    def _set_state(self, state: dict[str, Any]) -> None:
        self._u = np.array(state["u"], dtype=np.float64)


def initial_unit_mean(space: BoxSpace, mean: ArrayLike | None) -> FloatArray:
    """Initial mean in unit-cube coordinates, shape (dim,); the box center if ``mean`` is None."""
    m0 = space.center if mean is None else space.check(mean, "mean")
    return np.clip(space.to_unit(m0), 0.0, 1.0)


def check_rate(name: str, value: float | ArrayLike, dim: int) -> FloatArray:
    """A positive finite rate per parameter (a scalar is broadcast), shape (dim,).

    Raises
    ------
    ConfigError
        Not broadcastable to ``(dim,)``, not finite or not positive.
    """
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (dim,)).copy()
    except ValueError as exc:
        raise ConfigError(f"{name} must be a scalar or have shape ({dim},), got {value!r}") from exc
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise ConfigError(f"{name} must be finite and > 0, got {value!r}")
    return arr


def check_positive(name: str, value: float) -> float:
    """A positive finite scalar (a learning rate, a temperature).

    Raises
    ------
    ConfigError
        Not finite or not positive.
    """
    if not (np.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be finite and > 0, got {value!r}")
    return float(value)


def noise_inside(space: BoxSpace, theta: FloatArray, executed: FloatArray) -> FloatArray:
    """``eps = executed - theta``, nudged by ulps so that ``theta + eps`` stays in the box."""
    eps = executed - theta
    for _ in range(4):  # rounding of (theta + (x - theta)) is off by at most a few ulps
        y = theta + eps
        hi, lo = y > space.upper, y < space.lower
        if not (hi.any() or lo.any()):
            break
        eps = np.where(hi, np.nextafter(eps, -np.inf), np.where(lo, np.nextafter(eps, np.inf), eps))
    return eps
