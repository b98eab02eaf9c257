"""The plan record every planner returns, and the time-varying linear policy it defines.

All planners (time-varying LQR, iLQG, AICO) return a :class:`Plan`. Its policy is the affine
feedback law ``u_t = k_t + K_t x_t`` of eqs. (8.25), (8.26) (AICO writes ``o_t + O_t x_t``;
iLQG's ``u_bar_t + K_t (x_t - x_bar_t)`` is the same law with ``k_t = u_bar_t - K_t x_bar_t``),
clipped to the control bounds when executed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np

from ocskills.control.info import SolveInfo
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


@dataclass(frozen=True)
class TimeVaryingLinearPolicy:
    """``u_t = clip(k_t + K_t x, u_low, u_high)`` for ``t = 0 .. T-1``.

    Attributes
    ----------
    K : ndarray, shape (T, n_u, n_x)
        Feedback gains.
    k : ndarray, shape (T, n_u)
        Affine terms.
    u_low, u_high : ndarray, shape (n_u,)
        Control bounds (``-inf`` / ``inf`` for none).
    """

    K: FloatArray
    k: FloatArray
    u_low: FloatArray
    u_high: FloatArray

    def __post_init__(self) -> None:
        if self.K.ndim != 3:
            raise ShapeError("K", (None, None, None), self.K.shape)
        if self.k.shape != self.K.shape[:2]:
            raise ShapeError("k", self.K.shape[:2], self.k.shape)

    @property
    def horizon(self) -> int:
        """Number of control steps ``T``."""
        return int(self.K.shape[0])

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Control at step ``t``; steps past the horizon reuse the last gains."""
        if t < 0:
            raise ConfigError(f"time step must be >= 0, got {t}")
        i = min(int(t), self.horizon - 1)
        xv = check_array("x", x, (self.K.shape[2],))
        return np.clip(self.k[i] + self.K[i] @ xv, self.u_low, self.u_high)


#: The type of a plan's ``info`` record (:class:`~ocskills.control.info.SolveInfo` or a subclass).
InfoT = TypeVar("InfoT", bound=SolveInfo, covariant=True)


def _no_info() -> Any:
    return SolveInfo()


@dataclass(frozen=True)
class Plan(Generic[InfoT]):
    """Result of a planner.

    Attributes
    ----------
    x : ndarray, shape (T + 1, n_x)
        Planned (nominal) states.
    u : ndarray, shape (T, n_u)
        Planned (nominal) controls.
    K : ndarray, shape (T, n_u, n_x)
        Feedback gains of ``u_t = k_t + K_t x_t``.
    k : ndarray, shape (T, n_u)
        Affine terms of the same law.
    cost : float
        Cost of the nominal trajectory under the planner's cost.
    cost_history : tuple of float
        Cost after every iteration (first entry: the initial trajectory).
    converged : bool
        Whether the convergence criterion was met within the iteration budget.
    iterations : int
        Number of iterations run.
    u_low, u_high : ndarray, shape (n_u,)
        Control bounds the plan respects.
    info : SolveInfo
        The planner's typed record (:class:`~ocskills.control.lq.info.RiccatiInfo`,
        :class:`~ocskills.control.ilqg.info.ILQGInfo`,
        :class:`~ocskills.control.aico.info.AicoInfo`): stop reason, per-phase timings, and
        the solver's own extras (regularization history, messages, ...).
    """

    x: FloatArray
    u: FloatArray
    K: FloatArray
    k: FloatArray
    cost: float
    cost_history: tuple[float, ...]
    converged: bool
    iterations: int
    u_low: FloatArray
    u_high: FloatArray
    info: InfoT = field(default_factory=_no_info)

    def __post_init__(self) -> None:
        T, n_u = self.u.shape
        n_x = self.x.shape[1]
        if self.x.shape != (T + 1, n_x):
            raise ShapeError("plan states", (T + 1, n_x), self.x.shape)
        if self.K.shape != (T, n_u, n_x):
            raise ShapeError("plan gains K", (T, n_u, n_x), self.K.shape)
        if self.k.shape != (T, n_u):
            raise ShapeError("plan affine terms k", (T, n_u), self.k.shape)

    @property
    def horizon(self) -> int:
        """Number of control steps ``T``."""
        return int(self.u.shape[0])

    def policy(self) -> TimeVaryingLinearPolicy:
        """The plan's feedback law as a :class:`~ocskills.core.protocols.Policy`."""
        return TimeVaryingLinearPolicy(self.K, self.k, self.u_low, self.u_high)


def affine_terms(K: FloatArray, x: FloatArray, u: FloatArray) -> FloatArray:
    """``k_t = u_t - K_t x_t``: the affine term of a law tracking ``(x_t, u_t)``, shape (T, n_u)."""
    return u - np.einsum("tux,tx->tu", K, x[: u.shape[0]])
