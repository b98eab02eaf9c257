r"""Approximate Inference Control (AICO, Toussaint 2009) with torque and joint limits.

The planner of the thesis' Planning Movement Primitives (ch. 8.2.5), as extended in the
appendix of ch. 8 (eqs. (8.7)-(8.26), Algorithm 2). One iteration ("sweep"):

1. linearize the dynamics along the current trajectory, ``x_{t+1} ~ A_t x_t + a_t + B_t u_t``
   (eq. (8.12), :func:`~ocskills.control.dynamics.linearize.linearize_trajectory`);
2. compute the task messages ``phi_t = N[x | r_t, R_t]`` (eq. (8.13)) with the joint-limit
   terms, and the control priors ``N[u | h_t, H_hat_t]`` with the torque-limit terms
   (eq. (8.17)), both with active sets taken at the current trajectory;
3. forward messages ``alpha_t`` (eqs. (8.19)-(8.21)) from ``S_0 = 1e10 I``, ``s_0 = S_0 x_0``,
   backward messages ``beta_t`` (eqs. (8.22)-(8.24)) from ``beta_T = 1``;
4. the feedback controller ``u_t = o_t + O_t x_t`` (eqs. (8.25), (8.26));

   steps 3-4 are evaluated in Riccati form
   (:func:`~ocskills.control.aico.riccati_messages.backward_pass` and
   :func:`~ocskills.control.aico.riccati_messages.forward_pass`): algebraically the same messages,
   but ``Q_bar = Q + B H_hat^{-1} B^T`` of eq. (8.18) is never formed, so control costs down
   to ``H = 1e-9`` (Table 8.7) stay accurate (with the ``Q_bar`` form ``I + Q_bar V_bar`` is
   numerically singular there);
5. learning rate on the controller, ``o_hat = (1 - eta) o_hat + eta o`` (``O_hat`` likewise),
   and simulation of ``u_t = o_hat_t + O_hat_t x_t`` from ``x_0`` to get the new mode.

Iterations stop when the relative change of the intrinsic cost ``L`` (the trajectory cost plus
the active limit penalties, ch. 8.2.5) falls below ``tol``.

Divergence guard (not in the thesis; ``guard="off"`` by default, i.e. Algorithm 2 as printed):
``guard="on_failure"`` runs Algorithm 2 unchanged and, only if it fails (``SolverError`` /
``DivergenceError``), restarts from the initial trajectory as the Levenberg-Marquardt iteration
of :mod:`ocskills.control.aico.guard` (the proximal control term of :func:`proximal_prior`);
``guard="always"`` uses that iteration from the start. Plans that succeed without the guard
are identical with ``guard="on_failure"``.

Modules: the local model and the message sweep of one linearization (steps 2-4) are in
:mod:`ocskills.control.aico.sweep`, the rollout of the new mode (step 5) in
:mod:`ocskills.control.aico.rollout`, the guard in :mod:`ocskills.control.aico.guard`; the
message functions and the documented corrections of the printed equations are in
:mod:`ocskills.control.aico.gaussian_messages`. This module holds the driver :func:`aico` and
re-exports the names that used to live here.

Reading of Algorithm 2 where the listing is ambiguous:

- iteration ``k = 0`` applies ``u_t = o_t + O_t x_t`` and *sets* ``o_hat = o``, ``O_hat = O``
  (read literally, the listing leaves ``o_hat = 0`` there, so the ``k = 1`` blend would mix
  the new controller with the zero controller), and the new mode is simulated in every
  iteration, ``k = 0`` included (the listing shows the simulation only in the ``else`` branch);
- the thesis simulates the linearized model (``simulate="linear"``, the default); at a fixed
  point that trajectory satisfies the nonlinear dynamics (``info["dynamics_defect"]``
  measures the remaining defect). ``simulate="nonlinear"`` rolls out ``dynamics.step``.

Practical notes: on linear-quadratic problems one sweep is exact (``Q -> 0`` gives the
Riccati/LQR controller). On the 1-link pendulum swing-up with the torque limit 5 Nm < m g l
(dt = 0.05 s, T = 100) AICO converges from ``x_0`` held constant (no initial trajectory
needed) with the default ``eta = 1``, in about 60 sweeps, with either simulation. With
``eta = 0.5`` it did not converge within 200 sweeps there (blending controllers of different
torque-limit active sets keeps the active set oscillating; without limits ``eta = 0.5``
converges); ``eta = 0.8`` converged with ``simulate="nonlinear"``. Use ``eta = 1`` when
torque limits become active. On the 4-link balancer (dt = 10-20 ms, quadratic regulation
cost, Table 8.6 limits) pushes up to F = 12 Ns converge in 7-10 sweeps from ``x_0`` held
constant. With the same plain regulation cost (and no via-points, unlike the thesis' PMPs)
F = 15 and 20 Ns diverged with ``simulate="nonlinear"``, ``eta = 1``, and F = 25 Ns with
both simulations and ``eta`` in {0.5, 1}: the 70 Nm ankle limit cannot absorb the push, and
the torques demanded at the steps outside the current active set grow from sweep to sweep.
The ch8-balance4 PMP (Table 8.7 bounds, control costs down to 1e-9, 10 sweeps, T = 250,
100 uniformly random ``theta``, seeded) failed for 69 % of the candidates at F = 25 Ns and
51 % at F = 10 Ns, with either form of the messages (the ``Q_bar`` form raised "I + Q_bar
V_bar is singular" where the Riccati form reports the divergence itself); with
``guard="on_failure"`` or ``"always"`` none failed.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

# The driver looks these helpers up in this module's namespace at call time (the planner
# benchmark wraps linearize_trajectory, local_model, message_sweep and _simulate here).
from ocskills.control.aico.guard import (
    MAX_PROXIMAL_WEIGHT,
    MIN_PROXIMAL_RATIO,
    PROXIMAL_FACTOR,
    Iterate,
    proximal_iterations,
    proximal_prior,
    settled,
)
from ocskills.control.aico.rollout import BLOWUP
from ocskills.control.aico.rollout import simulate_mode as _simulate
from ocskills.control.aico.sweep import (
    Limits,
    Sweep,
    limit_terms,
    local_model,
    message_sweep,
    process_noise_covariance,
)
from ocskills.control.costs.trajectory_cost import TrajectoryCost
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.plan import Plan
from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError, SolverError
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

__all__ = [
    "BLOWUP",
    "MAX_PROXIMAL_WEIGHT",
    "MIN_PROXIMAL_RATIO",
    "PROXIMAL_FACTOR",
    "Limits",
    "Sweep",
    "aico",
    "local_model",
    "message_sweep",
    "proximal_prior",
    "straight_path",
]



def aico(
    dynamics: Dynamics,
    cost: TrajectoryCost,
    x0: Any,
    *,
    X_init: Any = None,
    U_init: Any = None,
    u_low: Any = None,
    u_high: Any = None,
    torque_limit_weight: Any = 1e4,
    x_low: Any = None,
    x_high: Any = None,
    state_limit_weight: Any = 1e4,
    process_noise: Any = 1e-6,
    control_noise_std: Any = None,
    eta: float = 1.0,
    max_iter: int = 100,
    tol: float = 1e-6,
    simulate: Literal["linear", "nonlinear"] = "linear",
    prior_precision: float = 1e10,
    compute_beliefs: bool = True,
    guard: Literal["off", "on_failure", "always"] = "off",
    proximal_weight: float = 1.0,
) -> Plan:
    r"""Plan with AICO for constrained systems (Algorithm 2 of the ch. 8 appendix).

    Parameters
    ----------
    dynamics : Dynamics
        Discrete dynamics ``x_{t+1} = f(x_t, u_t)`` with Jacobians.
    cost : TrajectoryCost
        Intrinsic cost ``L``; must have no state-control cross terms and ``l_uu > 0``.
    x0 : array_like, shape (n_x,)
        Initial state.
    X_init : array_like, shape (T + 1, n_x), optional
        Initial trajectory ``x_hat_{0:T}`` (e.g. the straight path through the via-points,
        :func:`straight_path`); default ``x_0`` held constant. ``X_init[0]`` is replaced by ``x0``.
    U_init : array_like, shape (T, n_u), optional
        Controls of the first linearization (default 0).
    u_low, u_high : array_like, shape (n_u,), optional
        Torque limits ``u_min``, ``u_max`` of eq. (8.17) (default none).
    torque_limit_weight : float or array_like (n_u,)
        Diagonal of ``H^U``, ``H^L`` where a limit is active [cost / unit(u)^2]. The penalty
        lets the nominal controls exceed a bound by about ``|d cost / d u| / (2 w)``; the
        plan's policy clips to the bounds.
    x_low, x_high : array_like, shape (n_x,), optional
        Joint (state) limits, ``-inf``/``inf`` where none.
    state_limit_weight : float or array_like (n_x,)
        Penalty weight of the joint limits.
    process_noise : float, array_like (n_x,), (n_x, n_x) or (T, n_x, n_x)
        ``Q_t`` of eq. (8.12) (a scalar means ``q I``); ``Q -> 0`` gives the deterministic
        optimal (LQR) controller.
    control_noise_std : array_like, shape (n_u,), optional
        Standard deviation of additive control noise (e.g. ``task.control_noise_std``); adds
        ``B_t diag(std^2) B_t^T`` to ``Q_t`` at every linearization.
    eta : float
        Learning rate on the feedback controller, ``0 < eta <= 1``.
    max_iter : int
        Maximum number of sweeps.
    tol : float
        Convergence: ``|L_k - L_{k-1}| <= tol * max(|L_{k-1}|, 1e-12)``.
    simulate : {"linear", "nonlinear"}
        Model used to simulate the new mode: the linearized system (the thesis) or
        ``dynamics.step``.
    prior_precision : float
        ``S_0`` of Algorithm 2.
    compute_beliefs : bool
        Compute forward messages and beliefs (needs invertible ``A_t``).
    guard : {"off", "on_failure", "always"}
        Divergence guard (module docstring): ``"off"`` is Algorithm 2; ``"on_failure"``
        restarts a failed run (``SolverError``/``DivergenceError``) as a Levenberg-Marquardt
        iteration with the proximal control term; ``"always"`` iterates that way from the
        start. A restart gets a fresh budget of ``max_iter`` sweeps (rejected ones included).
    proximal_weight : float
        Initial ``lambda`` of the guard [cost / unit(u)^2], in ``(0, MAX_PROXIMAL_WEIGHT)``.

    Returns
    -------
    Plan
        ``x, u`` the final mode, ``K = O_hat``, ``k = o_hat``; ``cost`` the intrinsic cost
        ``L`` (trajectory cost plus active limit penalties), ``cost_history`` ``L`` of the
        initial trajectory and after every sweep. ``info``: ``"task_cost"`` (cost without
        penalties), ``"penalty"``, ``"dynamics_defect"`` (max ``|x_{t+1} - f(x_t, u_t)|``),
        ``"sweep"`` (the last :class:`Sweep`: messages, beliefs, controller), ``"u_limit_active"``
        (steps with an active torque limit), ``"process_noise"``, ``"guard"`` (``mode``,
        ``restarted``, final ``lambda``; after a restart also ``reason``,
        ``unguarded_history``, ``unguarded_iterations``, ``accepted``, ``rejected``; then
        ``cost_history`` holds the initial and the accepted iterates of the guarded run and
        ``iterations`` counts all sweeps).

    Raises
    ------
    ShapeError, NonFiniteError
        Bad ``x0``, ``X_init``, ``U_init``.
    BoundsError
        A lower bound above its upper bound.
    ConfigError
        Bad options, non-PSD process noise, cross terms or a non-positive control cost.
    DivergenceError
        Non-finite or exploding messages or trajectories (with a guard: no accepted sweep,
        or ``lambda`` beyond :data:`MAX_PROXIMAL_WEIGHT` before any accepted sweep).
    SolverError
        A singular system in a message update (e.g. singular ``A_t`` with beliefs on).
    """
    n_x, n_u = int(dynamics.n_x), int(dynamics.n_u)
    T = int(cost.horizon)
    x0v = check_array("x0", x0, (n_x,))
    if not (isinstance(eta, float | int) and 0.0 < float(eta) <= 1.0):
        raise ConfigError(f"learning rate eta must lie in (0, 1], got {eta!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ConfigError(f"max_iter must be a positive integer, got {max_iter!r}")
    if not (np.isfinite(tol) and tol >= 0):
        raise ConfigError(f"tol must be a non-negative number, got {tol!r}")
    if simulate not in ("linear", "nonlinear"):
        raise ConfigError(f"simulate must be 'linear' or 'nonlinear', got {simulate!r}")
    if guard not in ("off", "on_failure", "always"):
        raise ConfigError(f"guard must be 'off', 'on_failure' or 'always', got {guard!r}")
    if not (np.isfinite(proximal_weight) and 0.0 < proximal_weight < MAX_PROXIMAL_WEIGHT):
        raise ConfigError(
            f"proximal_weight must lie in (0, {MAX_PROXIMAL_WEIGHT:.0e}), got {proximal_weight!r}"
        )
    if not (np.isfinite(prior_precision) and prior_precision > 0):
        raise ConfigError(f"prior_precision must be positive, got {prior_precision!r}")
    limits = limit_terms(u_low, u_high, torque_limit_weight, x_low, x_high, state_limit_weight,
                         n_u, n_x)
    ul, uh = limits.u_low, limits.u_high
    Q0 = process_noise_covariance(process_noise, T, n_x)
    sig2 = (np.zeros(n_u) if control_noise_std is None
            else check_array("control_noise_std", control_noise_std, (n_u,)) ** 2)
    X = (np.repeat(x0v[None], T + 1, axis=0) if X_init is None
         else check_array("X_init", X_init, (T + 1, n_x)).copy())
    X[0] = x0v
    U = np.zeros((T, n_u)) if U_init is None else check_array("U_init", U_init, (T, n_u)).copy()
    X_start, U_start = X.copy(), U.copy()

    def intrinsic(Xk: FloatArray, Uk: FloatArray) -> float:
        return float(cost.total(Xk, Uk)) + limits.penalty(Xk, Uk)

    def initial(Xk: FloatArray, Uk: FloatArray) -> Iterate:
        return Iterate(Xk, Uk, np.zeros((T, n_u)), np.zeros((T, n_u, n_x)), intrinsic(Xk, Uk),
                       None, Q0)

    def step(state: Iterate, first: bool, lam: float, it: int) -> Iterate:
        """One iteration of Algorithm 2 from ``state``, proximal weight ``lam``."""
        Xk, Uk = state.X, state.U
        A, B, a = linearize_trajectory(dynamics, Xk, Uk)
        Qk = Q0 if control_noise_std is None else Q0 + np.einsum("tiu,u,tju->tij", B, sig2, B)
        R, r, prior = local_model(cost, Xk, Uk, limits)
        H_hat, h = prior.H_hat, prior.h
        if lam > 0.0:
            H_hat, h = proximal_prior(H_hat, h, Uk, lam)
        with np.errstate(all="ignore"):
            sw = message_sweep(A, a, B, R, r, H_hat, h, Qk, x0v, prior_precision,
                               compute_beliefs)
        if not (np.all(np.isfinite(sw.o)) and np.all(np.isfinite(sw.O))):
            raise DivergenceError(
                f"AICO messages became non-finite in iteration {it}; the cost or dynamics "
                "produce an ill-posed local problem"
            )
        if first:  # first iteration: o_hat = o, O_hat = O
            o_new, O_new = sw.o.copy(), sw.O.copy()
        else:
            o_new = (1.0 - eta) * state.o + eta * sw.o
            O_new = (1.0 - eta) * state.O + eta * sw.O
        Xn, Un = _simulate(dynamics, x0v, o_new, O_new, A, a, B, simulate == "linear")
        L = intrinsic(Xn, Un)
        if not np.isfinite(L):
            raise DivergenceError(f"AICO intrinsic cost became non-finite in iteration {it}")
        return Iterate(Xn, Un, o_new, O_new, L, sw, Qk)

    state = initial(X, U)
    history = [state.L]
    converged = False
    iterations = 0
    guard_info: dict[str, Any] = {"mode": guard, "restarted": False, "lambda": 0.0}
    plain = guard != "always"
    if plain:
        try:
            for k in range(max_iter):
                iterations = k + 1
                state = step(state, k == 0, 0.0, k)
                prev = history[-1]
                history.append(state.L)
                if k >= 1 and settled(state.L, prev, tol):
                    converged = True
                    break
        except (SolverError, DivergenceError) as exc:
            if guard == "off":
                raise
            guard_info.update(restarted=True, reason=f"{type(exc).__name__}: {exc}",
                              unguarded_history=tuple(history), unguarded_iterations=iterations)
            plain = False
    if not plain:
        run = proximal_iterations(step, initial(X_start, U_start), max_iter, proximal_weight,
                                  tol, iterations)
        state, history, converged, iterations = run.state, run.history, run.converged, run.sweeps
        guard_info.update(**{"lambda": run.lam, "rejected": run.rejected,
                             "accepted": run.accepted})
    X, U, o_hat, O_hat, sweep, Q = state.X, state.U, state.o, state.O, state.sweep, state.Q
    F = np.asarray(dynamics.step(X[:-1], U), dtype=np.float64).reshape(T, n_x)
    info: dict[str, Any] = {
        "task_cost": float(cost.total(X, U)),
        "penalty": limits.penalty(X, U),
        "dynamics_defect": float(np.abs(F - X[1:]).max()),
        "sweep": sweep,
        "u_limit_active": int(np.sum(np.any((U > uh) | (U < ul), axis=1))),
        "process_noise": Q,
        "simulate": simulate,
        "eta": float(eta),
        "guard": guard_info,
    }
    return Plan(x=X, u=U, K=O_hat, k=o_hat, cost=history[-1], cost_history=tuple(history),
                converged=converged, iterations=iterations, u_low=ul, u_high=uh, info=info)


def straight_path(x0: Any, via_states: Any, via_steps: Any, horizon: int) -> FloatArray:
    """Initial trajectory: the piecewise-linear path from ``x0`` through the via-points.

    The thesis initializes AICO with "the direct path to the via-points" (ch. 8.2.5).

    Parameters
    ----------
    x0 : array_like, shape (n_x,)
    via_states : array_like, shape (N, n_x)
        Via-point states (the last usually the goal).
    via_steps : array_like of int, shape (N,)
        Strictly increasing steps ``0 < t_1 < ... <= T`` of the via-points.
    horizon : int
        ``T``; after the last via-point the path stays there.

    Returns
    -------
    ndarray, shape (T + 1, n_x)
    """
    x0v = check_array("x0", x0, (None,))
    G = check_array("via_states", via_states, (None, x0v.shape[0]))
    steps = np.asarray(via_steps)
    if steps.shape != (G.shape[0],) or not np.issubdtype(steps.dtype, np.integer):
        raise ShapeError("via_steps (integers)", (G.shape[0],), steps.shape)
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
    knots = np.concatenate([[0], steps])
    if np.any(np.diff(knots) <= 0) or knots[-1] > horizon:
        raise ConfigError(
            f"via_steps must be strictly increasing in (0, {horizon}], got {steps.tolist()}"
        )
    values = np.vstack([x0v, G])
    t = np.arange(horizon + 1)
    return np.stack([np.interp(t, knots, values[:, i]) for i in range(x0v.shape[0])], axis=1)
