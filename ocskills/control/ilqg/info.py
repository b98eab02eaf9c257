"""The ``Plan.info`` record of the iLQG planner (:mod:`ocskills.control.ilqg.driver`)."""

from __future__ import annotations

from dataclasses import dataclass

from ocskills.control.info import SolveInfo
from ocskills.core.types import BoolArray


@dataclass(frozen=True, kw_only=True, eq=False)
class ILQGInfo(SolveInfo):
    """What iLQG reports besides its plan.

    Attributes
    ----------
    stop_reason : str
        ``"relative_improvement"`` or ``"gradient"`` (converged), ``"max_iterations"``,
        ``"regularization_overflow"`` (``mu > mu_max``, not converged) or ``"callback"``.
    mu_history : tuple of float
        Regularization ``mu`` of every iteration's successful backward pass.
    alpha_history : tuple of float
        Accepted step size of every iteration (NaN: the line search found none).
    gradient_norm : tuple of float
        ``mean_t max_i |k_{t,i}| / (|u_{t,i}| + 1)`` of every iteration.
    expected_improvement : tuple of float
        ``-(dV_0 + dV_1)`` of every iteration (the full step's predicted improvement).
    free : ndarray of bool, shape (T, n_u), or None
        Controls not clamped at a limit in the last backward pass.
    mu : float
        Regularization at the end.
    expected_cost : float or None
        With a noise model: the expected cost of the plan's law under that noise (``None``
        when ``gains_current`` is false).
    gains_current : bool
        Whether ``K``, ``free`` and ``expected_cost`` come from a backward pass at the
        returned trajectory. ``False`` when the pass there failed (regularization overflow
        right after an accepted step: they are then the previous accepted trajectory's) or no
        pass ever succeeded (``K = 0``). The law ``u = k + K x`` reproduces the nominal
        trajectory either way (``k = u - K x``).
    """

    mu_history: tuple[float, ...] = ()
    alpha_history: tuple[float, ...] = ()
    gradient_norm: tuple[float, ...] = ()
    expected_improvement: tuple[float, ...] = ()
    free: BoolArray | None = None
    mu: float = 0.0
    gains_current: bool = True
