"""Settings of the AICO planner (:mod:`ocskills.control.aico.driver`).

Defaults follow Algorithm 2 of the ch. 8 appendix where it fixes a value, otherwise they are
marked "ours". The bounds themselves belong to the
:class:`~ocskills.control.problem.OptimalControlProblem`; the options hold the weights of
their penalty messages.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from numpy.typing import ArrayLike

from ocskills.control.aico.guard import MAX_PROXIMAL_WEIGHT, MIN_PROXIMAL_RATIO, PROXIMAL_FACTOR
from ocskills.control.aico.rollout import BLOWUP
from ocskills.core.options import (
    check_choice,
    check_flag,
    check_integer,
    check_numbers,
    check_real,
    is_real,
)

SIMULATE = ("linear", "nonlinear")
GUARDS = ("off", "on_failure", "always")


@dataclass(frozen=True, eq=False)
class AicoOptions:
    """Settings of :func:`~ocskills.control.aico.driver.aico` (every switch of the driver).

    Attributes
    ----------
    eta : float
        Learning rate on the feedback controller, ``0 < eta <= 1`` (Algorithm 2; default 1).
    max_iter : int
        Maximum number of sweeps, ``>= 1`` (ours: 100).
    tol : float
        Convergence: ``|L_k - L_{k-1}| <= tol * max(|L_{k-1}|, 1e-12)``, ``>= 0`` (ours: 1e-6).
    simulate : {"linear", "nonlinear"}
        Model used to simulate the new mode: the linearized system (Algorithm 2, default) or
        ``dynamics.step``.
    process_noise : float or array_like, (n_x,), (n_x, n_x) or (T, n_x, n_x)
        ``Q_t`` of eq. (8.12) (a scalar means ``q I``; ours: 1e-6); ``Q -> 0`` gives the
        deterministic optimal (LQR) controller. Positive semi-definite (checked at the solve).
    control_noise_std : array_like, shape (n_u,), optional
        Standard deviation of additive control noise; adds ``B_t diag(std^2) B_t^T`` to
        ``Q_t`` at every linearization (default none).
    torque_limit_weight : float or array_like (n_u,)
        Diagonal of ``H^U``, ``H^L`` of eq. (8.17) where a torque limit is active,
        ``> 0`` [cost / unit(u)^2] (ours: 1e4). The penalty lets the nominal controls exceed a
        bound by about ``|d cost / d u| / (2 w)``; the plan's policy clips to the bounds.
    state_limit_weight : float or array_like (n_x,)
        Penalty weight of the joint (state) limit messages, ``> 0`` (ours: 1e4).
    prior_precision : float
        ``S_0`` of Algorithm 2, ``> 0`` (1e10).
    compute_beliefs : bool
        Compute forward messages and beliefs (needs invertible ``A_t``; the controller does
        not use them). Default True.
    guard : {"off", "on_failure", "always"}
        Divergence guard (ours, not in the thesis; :mod:`ocskills.control.aico.guard`):
        ``"off"`` is Algorithm 2 (default); ``"on_failure"`` restarts a failed run
        (``SolverError``/``DivergenceError``) as a Levenberg-Marquardt iteration with the
        proximal control term; ``"always"`` iterates that way from the start. A restart gets a
        fresh budget of ``max_iter`` sweeps (rejected ones included).
    proximal_weight : float
        Initial ``lambda`` of the guard, in ``(0, max_proximal_weight)`` [cost / unit(u)^2]
        (ours: 1).
    proximal_factor : float
        Factor by which the guard raises (rejected sweep) or lowers (accepted) ``lambda``,
        ``> 1`` (ours: 10).
    max_proximal_weight : float
        The guard gives up when ``lambda`` would exceed this, ``> 0`` (ours: 1e12).
    min_proximal_ratio : float
        ``lambda`` falls to 0 (the plain sweep) below this fraction of ``proximal_weight``,
        in ``[0, 1)`` (ours: 1e-4).
    max_state : float
        A simulated mode whose state exceeds this magnitude counts as diverged, ``> 0``
        (ours: 1e10).
    compiled : bool
        Run the message passes as the numba kernels of
        :mod:`~ocskills.control.aico.riccati_kernel` (ours, default), or the numpy / LAPACK
        reference loops of :mod:`~ocskills.control.aico.riccati_messages`; plans agree to
        round-off.
    """

    eta: float = 1.0
    max_iter: int = 100
    tol: float = 1e-6
    simulate: Literal["linear", "nonlinear"] = "linear"
    process_noise: ArrayLike = 1e-6
    control_noise_std: ArrayLike | None = None
    torque_limit_weight: ArrayLike = 1e4
    state_limit_weight: ArrayLike = 1e4
    prior_precision: float = 1e10
    compute_beliefs: bool = True
    guard: Literal["off", "on_failure", "always"] = "off"
    proximal_weight: float = 1.0
    proximal_factor: float = PROXIMAL_FACTOR
    max_proximal_weight: float = MAX_PROXIMAL_WEIGHT
    min_proximal_ratio: float = MIN_PROXIMAL_RATIO
    max_state: float = BLOWUP
    compiled: bool = True

    def __post_init__(self) -> None:
        check_real(self, "eta", 0.0, 1.0, low_open=True)
        check_integer(self, "max_iter", 1)
        check_real(self, "tol", 0.0)
        check_choice(self, "simulate", SIMULATE)
        if is_real(self.process_noise):
            check_real(self, "process_noise", 0.0)
        else:
            check_numbers(self, "process_noise")
        if self.control_noise_std is not None:
            check_numbers(self, "control_noise_std", ">=")
        check_numbers(self, "torque_limit_weight", ">")
        check_numbers(self, "state_limit_weight", ">")
        check_real(self, "prior_precision", 0.0, low_open=True)
        check_flag(self, "compute_beliefs")
        check_choice(self, "guard", GUARDS)
        check_real(self, "max_proximal_weight", 0.0, low_open=True)
        check_real(self, "proximal_weight", 0.0, float(self.max_proximal_weight),
                   low_open=True, high_open=True)
        check_real(self, "proximal_factor", 1.0, low_open=True)
        check_real(self, "min_proximal_ratio", 0.0, 1.0, high_open=True)
        check_real(self, "max_state", 0.0, low_open=True)
        check_flag(self, "compiled")
