"""Settings of the time-varying LQR (Riccati) solver (:mod:`ocskills.control.lq.planner`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError


def _finite_or_none(owner: object, name: str) -> None:
    value = getattr(owner, name)
    if value is None:
        return
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.array(np.nan)
    if arr.ndim < 2 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{type(owner).__name__}.{name} must be a finite covariance matrix "
                          f"(or a stack of them, one per step) or None, got {value!r}")
    object.__setattr__(owner, name, arr)


@dataclass(frozen=True, eq=False)
class RiccatiOptions:
    """Settings of :func:`~ocskills.control.lq.planner.solve_riccati`.

    The solver linearizes the dynamics and expands the cost once along the initial trajectory
    and solves that LQ problem exactly (eqs. of :mod:`ocskills.control.lq.riccati`); the noise
    only enters the reported expected cost (certainty equivalence).

    Attributes
    ----------
    process_noise : array_like, shape (n_x, n_x) or (T, n_x, n_x), optional
        Covariance ``W_t`` of additive process noise (default none).
    control_noise : array_like, shape (n_u, n_u) or (T, n_u, n_u), optional
        Covariance of additive noise on the applied controls (default none).
    """

    process_noise: Any = None
    control_noise: Any = None

    def __post_init__(self) -> None:
        _finite_or_none(self, "process_noise")
        _finite_or_none(self, "control_noise")
