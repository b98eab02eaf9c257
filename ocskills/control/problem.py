r"""The finite-horizon optimal-control problem every planner solves.

.. math:: \min_{u_{0:T-1}} J(x_{0:T}, u_{0:T-1}) \quad \text{s.t.} \quad
          x_{t+1} = f(x_t, u_t), \; x_0 \text{ given}, \;
          u_{low} \le u_t \le u_{high}, \; x_{low} \le x_t \le x_{high}

with ``f`` a :class:`~ocskills.core.protocols.Dynamics` and ``J`` a
:class:`~ocskills.control.costs.trajectory_cost.TrajectoryCost` of horizon ``T``. The problem
is built (and validated) once; :func:`~ocskills.control.solve.solve` solves it with the
planner chosen by its options. How a planner treats the bounds is its own: iLQG keeps the
controls in the box (and has no state bounds), AICO adds penalty messages for both (eq.
(8.17)), the Riccati solver takes neither.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import TrajectoryCost
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray

#: Lower and upper bound, each an array, a scalar for every entry, or None (unbounded).
Bounds = tuple[ArrayLike | None, ArrayLike | None]


def box(name: str, bounds: Bounds | None, n: int) -> tuple[FloatArray, FloatArray]:
    """Validated ``(lower, upper)``, each shape (n,); ``None`` (either side too) is unbounded.

    Raises
    ------
    ShapeError
        A bound that is neither a scalar nor shape (n,) of real numbers, or ``bounds`` not a
        pair.
    BoundsError
        ``lower > upper`` somewhere, or a NaN bound.
    """
    if bounds is None:
        bounds = (None, None)
    if not (isinstance(bounds, tuple | list) and len(bounds) == 2):
        raise ShapeError(f"{name} (a pair (lower, upper))", (2,), np.shape(bounds))
    sides = []
    for side, value, fill in (("lower", bounds[0], -np.inf), ("upper", bounds[1], np.inf)):
        arr = np.full(n, fill) if value is None else check_array(
            f"{name} {side} bound", value, finite=False)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,):
            raise ShapeError(f"{name} {side} bound", (n,), arr.shape)
        sides.append(arr.copy())
    return check_bounds(name, sides[0], sides[1])


@dataclass(frozen=True, eq=False)
class OptimalControlProblem:
    """``min J`` subject to ``x_{t+1} = f(x_t, u_t)``, ``x_0`` and box bounds (module docstring).

    Parameters
    ----------
    dynamics : Dynamics
        Discrete dynamics with batched ``step`` and ``jacobians``.
    cost : TrajectoryCost
        Trajectory cost of horizon ``T``.
    x0 : array_like, shape (n_x,)
        Initial state (finite); stored as a float64 copy.
    horizon : int, optional
        Number of control steps ``T``; must equal ``cost.horizon`` (default: that).
    u_bounds : (lower, upper), optional
        Control bounds [control units], each a scalar or shape (n_u,); ``None`` for none.
        Stored as two arrays of shape (n_u,) (``-inf`` / ``inf`` where unbounded).
    x_bounds : (lower, upper), optional
        State bounds, each a scalar or shape (n_x,); stored like ``u_bounds``.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad ``x0`` or bound shapes.
    BoundsError
        A lower bound above its upper bound.
    ConfigError
        A horizon that is not a positive integer or differs from the cost's.
    """

    dynamics: Dynamics
    cost: TrajectoryCost
    x0: FloatArray
    horizon: int | None = None
    u_bounds: Bounds = (None, None)
    x_bounds: Bounds = (None, None)

    def __post_init__(self) -> None:
        n_x, n_u = int(self.dynamics.n_x), int(self.dynamics.n_u)
        T = int(self.cost.horizon)
        horizon = T if self.horizon is None else self.horizon
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
        if int(horizon) != T:
            raise ConfigError(f"horizon {horizon} differs from the cost's horizon {T}; build "
                              "the cost for the problem's horizon")
        object.__setattr__(self, "horizon", int(horizon))
        object.__setattr__(self, "x0", check_array("x0", self.x0, (n_x,)).copy())
        object.__setattr__(self, "u_bounds", box("control bounds", self.u_bounds, n_u))
        object.__setattr__(self, "x_bounds", box("state bounds", self.x_bounds, n_x))

    @property
    def T(self) -> int:
        """Number of control steps."""
        return int(self.cost.horizon)

    @property
    def n_x(self) -> int:
        """State dimension."""
        return int(self.dynamics.n_x)

    @property
    def n_u(self) -> int:
        """Control dimension."""
        return int(self.dynamics.n_u)

    @property
    def u_low(self) -> FloatArray:
        """Lower control bounds, shape (n_u,)."""
        return np.asarray(self.u_bounds[0])

    @property
    def u_high(self) -> FloatArray:
        """Upper control bounds, shape (n_u,)."""
        return np.asarray(self.u_bounds[1])

    @property
    def x_low(self) -> FloatArray:
        """Lower state bounds, shape (n_x,)."""
        return np.asarray(self.x_bounds[0])

    @property
    def x_high(self) -> FloatArray:
        """Upper state bounds, shape (n_x,)."""
        return np.asarray(self.x_bounds[1])

    @property
    def has_state_bounds(self) -> bool:
        """Whether some state bound is finite."""
        return bool(np.any(np.isfinite(self.x_low)) or np.any(np.isfinite(self.x_high)))

    @property
    def has_control_bounds(self) -> bool:
        """Whether some control bound is finite."""
        return bool(np.any(np.isfinite(self.u_low)) or np.any(np.isfinite(self.u_high)))
