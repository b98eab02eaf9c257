"""Settings of the iLQG planner (:mod:`ocskills.control.ilqg.driver`).

Defaults follow Y. Tassa's ``iLQG.m`` (Tassa, Mansard & Todorov, ICRA 2014,
doi:10.1109/ICRA.2014.6907001) except where marked "ours".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.control.ilqg.backward import REG_TYPES, NoiseModel
from ocskills.core.exceptions import ConfigError
from ocskills.core.options import check_choice, check_flag, check_integer, check_real, is_real

#: Step sizes of the line search, ``10^linspace(0, -3, 11)`` (Tassa's ``iLQG.m``).
DEFAULT_ALPHAS: tuple[float, ...] = tuple(float(a) for a in 10.0 ** np.linspace(0.0, -3.0, 11))


@dataclass(frozen=True)
class ILQGOptions:
    """Settings of :func:`~ocskills.control.ilqg.driver.ilqg` (every threshold of the driver).

    Attributes
    ----------
    max_iter : int
        Iteration budget, ``>= 1`` (ours: 100; Tassa 500).
    tol_fun : float
        Relative cost improvement below which the iteration has converged, ``>= 0`` (Tassa).
    tol_grad : float
        Normalized feed-forward size ``mean_t max_i |k_{t,i}| / (|u_{t,i}| + 1)`` below which
        the iteration has converged, ``>= 0`` (ours: 1e-5; Tassa 1e-4).
    gradient_mu_max : float
        The small-gradient test only stops while ``mu < gradient_mu_max``, ``>= 0`` (Tassa's
        ``lambda < 1e-5``).
    mu_init, mu_min, mu_max : float
        Initial, smallest non-zero and largest regularization, ``0 <= mu_min``,
        ``0 <= mu_init <= mu_max`` (``mu`` drops to 0 once it falls to ``mu_min``; overflow
        beyond ``mu_max`` stops). ``mu_init`` (ours: 1e-6; Tassa 1) is small so that a
        linear-quadratic problem is solved by the first, nearly exact Newton step; ``mu_min``
        1e-6 and ``mu_max`` 1e10 are Tassa's.
    mu_factor : float
        Growth factor ``f > 1`` of the regularization schedule (Tassa: 1.6).
    reg_type : {"control", "state"}
        Regularize ``Q_uu`` (Tassa's code default) or ``V_xx'`` (Tassa 2012).
    alphas : tuple of float
        Step sizes of the backtracking line search, each in ``(0, 1]``, largest first (Tassa).
    z_min : float
        Smallest accepted ratio of actual to expected improvement, finite (Tassa: 0).
    parallel_line_search : bool
        Roll out several step sizes at once (ours; see
        :func:`~ocskills.control.ilqg.driver.line_search_batches`). The accepted step is the
        same either way; ``False`` rolls them out one by one.
    max_state : float
        A line-search rollout whose state exceeds this magnitude counts as diverged, ``> 0``
        (ours: 1e8).
    noise : NoiseModel or None
        iLQG's noise model (Todorov & Li 2005): multiplicative control noise changes the plan,
        every part raises the expected cost ``plan.info.expected_cost`` (default none).
    compiled : bool
        Run the backward pass (with its box QPs) as the numba kernel of
        :mod:`~ocskills.control.ilqg.recursion_kernel` (ours, default), or the numpy / LAPACK
        reference loop of :mod:`~ocskills.control.ilqg.recursion`; plans agree to round-off.
        It also lets the forward pass use a CasADi step's generated C code (``c_code``)
        instead of CasADi's virtual machine (the two agree bit for bit).
    """

    max_iter: int = 100
    tol_fun: float = 1e-7
    tol_grad: float = 1e-5
    gradient_mu_max: float = 1e-5
    mu_init: float = 1e-6
    mu_min: float = 1e-6
    mu_max: float = 1e10
    mu_factor: float = 1.6
    reg_type: str = "control"
    alphas: tuple[float, ...] = DEFAULT_ALPHAS
    z_min: float = 0.0
    parallel_line_search: bool = True
    max_state: float = 1e8
    noise: NoiseModel | None = None
    compiled: bool = True

    def __post_init__(self) -> None:
        check_integer(self, "max_iter", 1)
        for name in ("tol_fun", "tol_grad", "gradient_mu_max", "mu_min", "mu_init"):
            check_real(self, name, 0.0)
        check_real(self, "mu_max", float(self.mu_init))
        check_real(self, "mu_factor", 1.0, low_open=True)
        check_choice(self, "reg_type", REG_TYPES)
        if not (isinstance(self.alphas, tuple) and self.alphas and all(
                is_real(a) and 0.0 < a <= 1.0 for a in self.alphas)):
            raise ConfigError("ILQGOptions.alphas must be a non-empty tuple of step sizes in "
                              f"(0, 1], got {self.alphas!r}")
        check_real(self, "z_min")
        check_flag(self, "parallel_line_search")
        check_real(self, "max_state", 0.0, low_open=True)
        check_flag(self, "compiled")
        if self.noise is not None and not isinstance(self.noise, NoiseModel):
            raise ConfigError(f"ILQGOptions.noise must be a NoiseModel or None, got "
                              f"{type(self.noise).__name__}")
