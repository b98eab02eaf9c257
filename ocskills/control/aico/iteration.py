r"""One iteration of AICO's Algorithm 2 (ch. 8 appendix) on a fixed problem, as a callable.

:class:`AicoIteration` holds what stays fixed during a solve (dynamics, cost, limits, noise,
settings, the phase timer) and maps an :class:`~ocskills.control.aico.guard.Iterate` to the
next: linearize (eq. (8.12)), local model (eqs. (8.13), (8.17)), proximal term if the guard
asks for one, message sweep (eqs. (8.19)-(8.26)), learning rate ``o_hat = (1 - eta) o_hat +
eta o`` (``O_hat`` likewise; the first iteration sets ``o_hat = o``) and the simulation of the
new mode. It is the ``step`` of :func:`~ocskills.control.aico.guard.proximal_iterations` and of
the plain loop of :func:`~ocskills.control.aico.driver.solve_aico`.
"""

from __future__ import annotations

import time

import numpy as np

from ocskills.control.aico.guard import Iterate, proximal_prior
from ocskills.control.aico.options import AicoOptions
from ocskills.control.aico.rollout import simulate_mode
from ocskills.control.aico.sweep import Limits, local_model, message_sweep
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.info import PhaseTimer
from ocskills.control.problem import OptimalControlProblem
from ocskills.core.exceptions import DivergenceError
from ocskills.core.types import FloatArray


class AicoIteration:
    """Algorithm 2's iteration ``Iterate -> Iterate`` (module docstring).

    Parameters
    ----------
    problem : OptimalControlProblem
        Dynamics, intrinsic cost and ``x0``.
    options : AicoOptions
        Settings (``eta``, ``simulate``, ``prior_precision``, ``compute_beliefs``,
        ``max_state``, ``compiled``).
    limits : Limits
        Torque and joint limits with their weights.
    process_noise : ndarray, shape (T, n_x, n_x)
        ``Q_t`` without the control noise.
    control_variance : ndarray, shape (n_u,) or None
        ``std^2`` of the additive control noise (adds ``B diag(std^2) B^T`` to ``Q_t``).
    timer : PhaseTimer
        Receives the phases of every iteration.
    """

    def __init__(self, problem: OptimalControlProblem, options: AicoOptions, limits: Limits,
                 process_noise: FloatArray, control_variance: FloatArray | None,
                 timer: PhaseTimer) -> None:
        self.problem, self.options, self.limits = problem, options, limits
        self.process_noise, self.control_variance = process_noise, control_variance
        self.timer = timer

    def intrinsic(self, X: FloatArray, U: FloatArray) -> float:
        """Intrinsic cost ``L``: the trajectory cost plus the active limit penalties."""
        return float(self.problem.cost.total(X, U)) + self.limits.penalty(X, U)

    def initial(self, X: FloatArray, U: FloatArray) -> Iterate:
        """The iterate of an initial trajectory: zero controller, no sweep."""
        T, n_u, n_x = U.shape[0], U.shape[1], X.shape[1]
        return Iterate(X, U, np.zeros((T, n_u)), np.zeros((T, n_u, n_x)), self.intrinsic(X, U),
                       None, self.process_noise)

    def __call__(self, state: Iterate, first: bool, lam: float, it: int) -> Iterate:
        """One iteration from ``state`` with proximal weight ``lam`` (0: Algorithm 2 itself).

        Raises
        ------
        DivergenceError
            Non-finite controller or intrinsic cost, or a diverging simulated mode.
        SolverError
            A singular system in the message passes.
        """
        opts, timer, dynamics = self.options, self.timer, self.problem.dynamics
        Xk, Uk = state.X, state.U
        t0 = time.perf_counter()
        A, B, a = linearize_trajectory(dynamics, Xk, Uk, opts.compiled)
        timer.add("linearize", t0)
        Qk = self.process_noise
        if self.control_variance is not None:
            Qk = Qk + np.einsum("tiu,u,tju->tij", B, self.control_variance, B)
        t0 = time.perf_counter()
        R, r, prior = local_model(self.problem.cost, Xk, Uk, self.limits)
        timer.add("cost_expansion", t0)
        H_hat, h = prior.H_hat, prior.h
        if lam > 0.0:
            H_hat, h = proximal_prior(H_hat, h, Uk, lam)
        t0 = time.perf_counter()
        with np.errstate(all="ignore"):
            sw = message_sweep(A, a, B, R, r, H_hat, h, Qk, self.problem.x0,
                               opts.prior_precision, opts.compute_beliefs, opts.compiled)
        timer.add("backward", t0)
        if not (np.all(np.isfinite(sw.o)) and np.all(np.isfinite(sw.O))):
            raise DivergenceError(
                f"AICO messages became non-finite in iteration {it}; the cost or dynamics "
                "produce an ill-posed local problem"
            )
        eta = float(opts.eta)
        if first:  # first iteration: o_hat = o, O_hat = O
            o_new, O_new = sw.o.copy(), sw.O.copy()
        else:
            o_new = (1.0 - eta) * state.o + eta * sw.o
            O_new = (1.0 - eta) * state.O + eta * sw.O
        t0 = time.perf_counter()
        Xn, Un = simulate_mode(dynamics, self.problem.x0, o_new, O_new, A, a, B,
                               opts.simulate == "linear", opts.max_state, opts.compiled)
        timer.add("forward", t0)
        L = self.intrinsic(Xn, Un)
        if not np.isfinite(L):
            raise DivergenceError(f"AICO intrinsic cost became non-finite in iteration {it}")
        return Iterate(Xn, Un, o_new, O_new, L, sw, Qk)
