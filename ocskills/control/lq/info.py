"""The ``Plan.info`` record of the time-varying LQR (Riccati) solver."""

from __future__ import annotations

from dataclasses import dataclass

from ocskills.control.info import SolveInfo
from ocskills.core.types import FloatArray


@dataclass(frozen=True, kw_only=True, eq=False)
class RiccatiInfo(SolveInfo):
    """What the Riccati solver reports besides its plan.

    Attributes
    ----------
    stop_reason : str
        ``"solved"`` (one backward and one forward pass).
    P, p, s : ndarray, shape (T + 1, n_x, n_x), (T + 1, n_x), (T + 1,)
        Value function ``V_t(x) = x^T P_t x / 2 + p_t^T x + s_t``.
    optimal_cost : float
        ``V_0(x_0)`` (equal to the plan's cost up to round-off).
    expected_cost : float or None
        With process or control noise: :func:`~ocskills.control.lq.riccati.expected_cost`.
    """

    P: FloatArray
    p: FloatArray
    s: FloatArray
    optimal_cost: float
