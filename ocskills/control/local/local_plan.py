"""A local controller's plan for one edge of an adaptive state graph (thesis Sec. 3.2.1).

A local controller ``a(e)`` steers the system from ``x_i`` to ``x_j`` under the approximate model
``f_hat``; here its plan is the control sequence held over steps of ``dt``, so that the same plan
can be simulated on ``f_hat`` and executed in the true environment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray


def check_plan_options(dt: float, max_steps: int) -> tuple[float, int]:
    """Validate a controller's control step ``dt`` [s] (> 0) and ``max_steps`` (>= 1).

    Raises
    ------
    ConfigError
        Naming the bad value.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be a positive time step [s], got {dt}")
    if max_steps < 1:
        raise ConfigError(f"max_steps must be >= 1, got {max_steps}")
    return float(dt), int(max_steps)


@dataclass(frozen=True)
class LocalPlan:
    """Open-loop plan of a local controller from ``start`` to ``target``.

    Attributes
    ----------
    start, target : ndarray, shape (n_x,)
        States the plan connects.
    controls : ndarray, shape (n_steps, n_u)
        Controls, each held for one step of ``dt``.
    dt : float
        Control step [s].
    """

    start: FloatArray
    target: FloatArray
    controls: FloatArray
    dt: float

    @property
    def n_steps(self) -> int:
        """Number of control steps."""
        return int(self.controls.shape[0])

    @property
    def duration(self) -> float:
        """Transition time ``t(e) = n_steps dt`` [s]."""
        return self.n_steps * self.dt


@runtime_checkable
class LocalController(Protocol):
    """Connects two nearby states under the approximate model ``f_hat`` (Sec. 3.2.2)."""

    dt: float

    def plan(self, start: FloatArray, target: FloatArray) -> LocalPlan | None:
        """The plan from ``start`` to ``target`` (n_x,), or ``None`` if they cannot be connected."""
        ...
