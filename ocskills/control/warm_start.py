"""Initial guesses of a planner: nothing, controls ``U``, a trajectory ``(X, U)`` or a ``Plan``."""

from __future__ import annotations

from typing import Any, NamedTuple

from numpy.typing import ArrayLike

from ocskills.control.plan import Plan
from ocskills.control.problem import OptimalControlProblem
from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: What ``solve(..., init=...)`` accepts: ``None``, controls (T, n_u), ``(X, U)`` or a Plan.
Init = Plan[Any] | FloatArray | tuple[ArrayLike, ArrayLike] | None


class WarmStart(NamedTuple):
    """A validated initial guess.

    Attributes
    ----------
    X : ndarray, shape (T + 1, n_x), or None
        Initial states (from ``(X, U)`` or a plan).
    U : ndarray, shape (T, n_u), or None
        Initial controls.
    plan : Plan or None
        The plan warm-started from (solvers may reuse its feedback law).
    """

    X: FloatArray | None
    U: FloatArray | None
    plan: Plan[Any] | None


def warm_start(problem: OptimalControlProblem, init: Init) -> WarmStart:
    """Validate ``init`` against ``problem`` (shapes, finiteness); arrays are copied.

    Raises
    ------
    ShapeError, NonFiniteError
        ``U`` not (T, n_u) or ``X`` not (T + 1, n_x), or non-finite entries.
    ConfigError
        A tuple that is not a pair ``(X, U)``.
    """
    T, n_x, n_u = problem.T, problem.n_x, problem.n_u
    if init is None:
        return WarmStart(None, None, None)
    if isinstance(init, Plan):
        X = check_array("init plan states", init.x, (T + 1, n_x)).copy()
        U = check_array("init plan controls", init.u, (T, n_u)).copy()
        return WarmStart(X, U, init)
    if isinstance(init, tuple):
        if len(init) != 2:
            raise ConfigError(f"init must be a Plan, controls U or a pair (X, U); got a tuple "
                              f"of {len(init)} entries")
        X = check_array("init states X", init[0], (T + 1, n_x)).copy()
        U = check_array("init controls U", init[1], (T, n_u)).copy()
        return WarmStart(X, U, None)
    U = check_array("init controls U (one row per step of the cost's horizon)", init,
                    (T, n_u)).copy()
    return WarmStart(None, U, None)
