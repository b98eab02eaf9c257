r"""Time-invariant affine state feedback, e.g. an infinite-horizon LQR law.

.. math:: u = \mathrm{clip}\big(u_r + K (x - x_r),\ u_{low},\ u_{high}\big)

in the package convention ``u = k + K x`` (:mod:`ocskills.control.plan`), so an
:class:`~ocskills.control.lq.lqr.LqrResult` enters with its ``feedback = -K_{lqr}``
(:meth:`LinearFeedback.from_lqr`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.lq.lqr import LqrResult
from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


@dataclass(frozen=True)
class LinearFeedback:
    """``u = clip(u_ref + K (x - x_ref), u_low, u_high)`` at every step (module docstring).

    Attributes
    ----------
    K : ndarray, shape (n_u, n_x)
        Feedback gain [control unit / state unit] (package sign: ``u = k + K x``).
    x_ref : ndarray, shape (n_x,)
        Reference state the law regulates to.
    u_ref : ndarray, shape (n_u,)
        Control at ``x_ref`` (default zeros).
    u_low, u_high : ndarray, shape (n_u,)
        Control bounds (default ``-inf`` / ``inf``: no clipping).
    """

    K: FloatArray
    x_ref: FloatArray
    u_ref: FloatArray = field(default_factory=lambda: np.zeros(0))
    u_low: FloatArray = field(default_factory=lambda: np.zeros(0))
    u_high: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        gain = check_array("K", self.K, ndim=2)
        n_u, n_x = gain.shape
        checked = {
            "K": gain,
            "x_ref": check_array("x_ref", self.x_ref, (n_x,)),
            "u_ref": check_array("u_ref", self.u_ref if np.size(self.u_ref) else np.zeros(n_u),
                                 (n_u,)),
            "u_low": check_array("u_low", self.u_low if np.size(self.u_low)
                                 else np.full(n_u, -np.inf), (n_u,), finite=False),
            "u_high": check_array("u_high", self.u_high if np.size(self.u_high)
                                  else np.full(n_u, np.inf), (n_u,), finite=False),
        }
        if np.any(np.isnan(checked["u_low"])) or np.any(np.isnan(checked["u_high"])):
            raise ConfigError("u_low and u_high must not be NaN (use -inf / inf for no bound)")
        if np.any(checked["u_low"] > checked["u_high"]):
            raise ConfigError(
                f"u_low must be <= u_high, got {checked['u_low']} and {checked['u_high']}"
            )
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_lqr(
        cls,
        result: LqrResult,
        x_ref: ArrayLike,
        u_ref: ArrayLike | None = None,
        u_low: ArrayLike | None = None,
        u_high: ArrayLike | None = None,
    ) -> LinearFeedback:
        """The law ``u = u_ref - K_lqr (x - x_ref)`` of an LQR solution at ``(x_ref, u_ref)``."""
        empty = np.zeros(0)
        return cls(result.feedback, np.asarray(x_ref, dtype=float),
                   empty if u_ref is None else np.asarray(u_ref, dtype=float),
                   empty if u_low is None else np.asarray(u_low, dtype=float),
                   empty if u_high is None else np.asarray(u_high, dtype=float))

    @property
    def n_x(self) -> int:
        """State dimension."""
        return int(self.K.shape[1])

    @property
    def n_u(self) -> int:
        """Control dimension."""
        return int(self.K.shape[0])

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Control (n_u,) at state ``x`` (n_x,); the law does not depend on the step ``t``."""
        xv = check_array("x", x, (self.n_x,))
        return np.asarray(np.clip(self.u_ref + self.K @ (xv - self.x_ref), self.u_low,
                                  self.u_high))
