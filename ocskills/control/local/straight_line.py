r"""Straight-line local controller for velocity-controlled systems (thesis Sec. 3.2.2, 3.5.1).

For ``x_dot = u`` with ``|u_i| <= u_max,i`` the fastest straight connection of ``x_i`` and ``x_j``
moves every coordinate at a constant velocity, the slowest coordinate at its bound:

.. math:: T^* = \max_i \frac{|x_{j,i} - x_{i,i}|}{u_{max,i}}, \qquad n = \lceil T^* / dt \rceil,
          \qquad u = \frac{x_j - x_i}{n\, dt},

so that under the exact discretization ``x' = x + dt u`` the plan reaches ``x_j`` after ``n``
steps.
"""

from __future__ import annotations

import math

import numpy as np

from ocskills.control.local.local_plan import LocalPlan, check_plan_options
from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


class StraightLineController:
    """Straight lines at the largest speed the bounds allow (see the module docstring).

    Parameters
    ----------
    max_speed : array_like, shape (n_x,)
        Velocity bounds ``u_max`` (> 0) [state units / s].
    dt : float
        Control step [s].
    max_steps : int
        Longest plan; farther targets are not connected (``plan`` returns ``None``).
    """

    def __init__(self, max_speed: FloatArray, dt: float, max_steps: int = 1000) -> None:
        speed = check_array("max_speed", max_speed, ndim=1)
        if speed.size == 0 or np.any(speed <= 0):
            raise ConfigError(f"max_speed must be positive per coordinate, got {speed}")
        self.max_speed = speed
        self.dt, self.max_steps = check_plan_options(dt, max_steps)

    def min_time(self, start: FloatArray, target: FloatArray) -> float:
        """``T*`` of the module docstring [s]."""
        return float(np.max(np.abs(target - start) / self.max_speed))

    def plan(self, start: FloatArray, target: FloatArray) -> LocalPlan | None:
        """Constant-velocity plan over ``n = ceil(T*/dt)`` steps (``None`` beyond ``max_steps``).

        Raises
        ------
        ShapeError, NonFiniteError
            If ``start`` or ``target`` is not a finite (n_x,) vector.
        """
        n_x = self.max_speed.size
        x0 = check_array("start", start, (n_x,))
        x1 = check_array("target", target, (n_x,))
        n = max(1, math.ceil(self.min_time(x0, x1) / self.dt - 1e-9))
        if n > self.max_steps:
            return None
        u = (x1 - x0) / (n * self.dt)
        return LocalPlan(x0.copy(), x1.copy(), np.tile(u, (n, 1)), self.dt)
