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
the active limit penalties, ch. 8.2.5) falls below ``tol``, after ``max_iter`` sweeps, or when
the callback asks to.

Divergence guard (not in the thesis; ``guard="off"`` by default, i.e. Algorithm 2 as printed):
``guard="on_failure"`` runs Algorithm 2 unchanged and, only if it fails (``SolverError`` /
``DivergenceError``), restarts from the initial trajectory as the Levenberg-Marquardt iteration
of :mod:`ocskills.control.aico.guard` (the proximal control term of :func:`proximal_prior`);
``guard="always"`` uses that iteration from the start. Plans that succeed without the guard
are identical with ``guard="on_failure"``.

Reading of Algorithm 2 where the listing is ambiguous:

- iteration ``k = 0`` applies ``u_t = o_t + O_t x_t`` and *sets* ``o_hat = o``, ``O_hat = O``
  (read literally, the listing leaves ``o_hat = 0`` there, so the ``k = 1`` blend would mix
  the new controller with the zero controller), and the new mode is simulated in every
  iteration, ``k = 0`` included (the listing shows the simulation only in the ``else`` branch);
- the thesis simulates the linearized model (``simulate="linear"``, the default); at a fixed
  point that trajectory satisfies the nonlinear dynamics (``plan.info.dynamics_defect``
  measures the remaining defect). ``simulate="nonlinear"`` rolls out ``dynamics.step``.

A warm start from a :class:`~ocskills.control.plan.Plan` also takes its feedback law as
``o_hat = k``, ``O_hat = K``: the first sweep is then blended like any later one, and the
convergence test applies from that sweep on.

Modules: the local model and the message sweep of one linearization (steps 2-4) are in
:mod:`ocskills.control.aico.sweep`, the rollout of the new mode (step 5) in
:mod:`ocskills.control.aico.rollout`, the guard in :mod:`ocskills.control.aico.guard`, the
settings in :mod:`ocskills.control.aico.options`; the message functions and the documented
corrections of the printed equations are in :mod:`ocskills.control.aico.gaussian_messages`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.aico.guard import (
    MAX_PROXIMAL_WEIGHT,
    MIN_PROXIMAL_RATIO,
    PROXIMAL_FACTOR,
    Iterate,
    proximal_iterations,
    proximal_prior,
    settled,
)
from ocskills.control.aico.info import AicoInfo, GuardInfo
from ocskills.control.aico.iteration import AicoIteration
from ocskills.control.aico.options import AicoOptions
from ocskills.control.aico.rollout import BLOWUP
from ocskills.control.aico.sweep import (
    Limits,
    Sweep,
    limit_terms,
    local_model,
    message_sweep,
    process_noise_covariance,
)
from ocskills.control.costs.trajectory_cost import TrajectoryCost
from ocskills.control.info import (
    IterationCallback,
    IterationRecord,
    PhaseTimer,
    PhaseTimings,
    stop_requested,
    timings_since,
)
from ocskills.control.plan import Plan
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.warm_start import Init, warm_start
from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError, SolverError
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

__all__ = [
    "BLOWUP",
    "MAX_PROXIMAL_WEIGHT",
    "MIN_PROXIMAL_RATIO",
    "PROXIMAL_FACTOR",
    "AicoOptions",
    "Limits",
    "Sweep",
    "aico",
    "local_model",
    "message_sweep",
    "proximal_prior",
    "solve_aico",
    "straight_path",
]


def solve_aico(
    problem: OptimalControlProblem,
    options: AicoOptions | None = None,
    init: Init = None,
    callback: IterationCallback | None = None,
) -> Plan[AicoInfo]:
    r"""Plan ``problem`` with AICO for constrained systems (Algorithm 2 of the ch. 8 appendix).

    The problem's control bounds are the torque limits ``u_min``, ``u_max`` of eq. (8.17), its
    state bounds the joint limits; both enter as penalty messages with the options' weights.

    Parameters
    ----------
    problem : OptimalControlProblem
        Dynamics ``x_{t+1} = f(x_t, u_t)`` with Jacobians; the intrinsic cost ``L`` (no
        state-control cross terms, ``l_uu > 0``); ``x0``; bounds.
    options : AicoOptions, optional
        Settings (default :class:`~ocskills.control.aico.options.AicoOptions`).
    init : Plan, array_like (T, n_u) or (X, U), optional
        Initial trajectory ``x_hat_{0:T}`` and controls of the first linearization: a pair
        ``(X, U)`` (e.g. the straight path through the via-points, :func:`straight_path`),
        controls ``U`` (with ``x_0`` held constant), or a plan (its trajectory and its
        feedback law, module docstring). Default: ``x_0`` held constant, ``U = 0``. The first
        state is replaced by ``x0``.
    callback : IterationCallback, optional
        Called after every sweep with an :class:`~ocskills.control.info.IterationRecord`
        (``cost = L``, ``regularization`` the guard's ``lambda``, ``step = eta``); returning
        ``True`` stops.

    Returns
    -------
    Plan[AicoInfo]
        ``x, u`` the final mode, ``K = O_hat``, ``k = o_hat``; ``cost`` the intrinsic cost
        ``L`` (trajectory cost plus active limit penalties), ``cost_history`` ``L`` of the
        initial trajectory and after every sweep (after a guard restart: the initial and the
        accepted iterates of the guarded run; ``iterations`` then counts all sweeps), and the
        :class:`~ocskills.control.aico.info.AicoInfo` record.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad ``init``, ``control_noise_std`` or ``process_noise`` shapes.
    ConfigError
        Non-PSD process noise, limit weights of the wrong size, cross terms or a
        non-positive control cost.
    DivergenceError
        Non-finite or exploding messages or trajectories (with a guard: no accepted sweep,
        or ``lambda`` beyond ``max_proximal_weight`` before any accepted sweep).
    SolverError
        A singular system in a message update (e.g. singular ``A_t`` with beliefs on).
    """
    opts = AicoOptions() if options is None else options
    x0v, n_x, n_u, T = problem.x0, problem.n_x, problem.n_u, problem.T
    limits = limit_terms(problem.u_low, problem.u_high, opts.torque_limit_weight,
                         problem.x_low, problem.x_high, opts.state_limit_weight, n_u, n_x)
    Q0 = process_noise_covariance(opts.process_noise, T, n_x)
    sig2 = (check_array("control_noise_std", opts.control_noise_std, (n_u,)) ** 2
            if opts.control_noise_std is not None else None)
    start = warm_start(problem, init)
    X = np.repeat(x0v[None], T + 1, axis=0) if start.X is None else start.X
    X[0] = x0v
    U = np.zeros((T, n_u)) if start.U is None else start.U
    X_start, U_start = X.copy(), U.copy()
    timer = PhaseTimer()
    step = AicoIteration(problem, opts, limits, Q0, sig2, timer)
    before = [PhaseTimings()]

    def report(index: int, L: float, lam: float, accepted: bool) -> bool:
        record = IterationRecord(index, L, lam, float(opts.eta), accepted,
                                 timings_since(timer, before[0]))
        before[0] = timer.timings()
        return stop_requested(callback, record)

    warm = start.plan
    if warm is None:
        state = step.initial(X, U)
    else:
        state = Iterate(X, U, warm.k.copy(), warm.K.copy(), step.intrinsic(X, U), None, Q0)
    guard = GuardInfo(mode=opts.guard)
    plain = opts.guard != "always"
    history, converged, stop, iterations = [state.L], False, "max_iterations", 0
    if plain:
        run0 = _plain_iterations(step, state, warm is not None, opts, report)
        state, history, converged, stop, iterations = run0[:5]
        if run0.failure is not None:
            exc = run0.failure
            guard = GuardInfo(mode=opts.guard, restarted=True,
                              reason=f"{type(exc).__name__}: {exc}",
                              unguarded_history=tuple(history),
                              unguarded_iterations=iterations)
            plain = False
    if not plain:
        run1 = _guarded_iterations(step, step.initial(X_start, U_start), iterations, opts,
                                   report, guard)
        state, history, converged, stop, iterations = run1[:5]
        guard = run1.guard
    info = _info(problem, limits, state, stop, timer, opts, guard)
    return Plan(x=state.X, u=state.U, K=state.O, k=state.o, cost=history[-1],
                cost_history=tuple(history), converged=converged, iterations=iterations,
                u_low=limits.u_low, u_high=limits.u_high, info=info)


class _PlainRun(NamedTuple):
    """Result of :func:`_plain_iterations`; ``failure`` is set when the guard must restart."""

    state: Iterate
    history: list[float]
    converged: bool
    stop: str
    iterations: int
    failure: SolverError | DivergenceError | None


class _GuardedRun(NamedTuple):
    """Result of :func:`_guarded_iterations`, with the guard's record."""

    state: Iterate
    history: list[float]
    converged: bool
    stop: str
    iterations: int
    guard: GuardInfo


def _guarded_iterations(step: AicoIteration, start: Iterate, done: int, opts: AicoOptions,
                        report: Callable[[int, float, float, bool], bool],
                        guard: GuardInfo) -> _GuardedRun:
    """The Levenberg-Marquardt iteration of the guard from ``start``, ``done`` sweeps counted.

    ``guard`` holds what the plain run left (restart reason, unguarded history); the returned
    record adds the proximal weight and the accepted and rejected sweeps.
    """
    run = proximal_iterations(step, start, opts.max_iter, opts.proximal_weight, opts.tol, done,
                              factor=opts.proximal_factor, max_weight=opts.max_proximal_weight,
                              min_ratio=opts.min_proximal_ratio, hook=report)
    info = GuardInfo(mode=guard.mode, restarted=guard.restarted, proximal_weight=run.lam,
                     reason=guard.reason, unguarded_history=guard.unguarded_history,
                     unguarded_iterations=guard.unguarded_iterations,
                     accepted=run.accepted, rejected=run.rejected)
    return _GuardedRun(run.state, run.history, run.converged, run.stop_reason,
                       run.sweeps, info)


def _plain_iterations(step: AicoIteration, state: Iterate, warm: bool, opts: AicoOptions,
                      report: Callable[[int, float, float, bool], bool]) -> _PlainRun:
    """Algorithm 2 as printed: up to ``max_iter`` sweeps until the cost has settled.

    The convergence test applies from the second sweep on (from the first after a warm start
    from a plan); ``report`` is called after every sweep and returns whether to stop. A
    ``SolverError`` / ``DivergenceError`` is raised with ``guard="off"`` and returned as
    ``failure`` otherwise.
    """
    history = [state.L]
    converged, stop, iterations = False, "max_iterations", 0
    try:
        for k in range(opts.max_iter):
            iterations = k + 1
            state = step(state, k == 0 and not warm, 0.0, k)
            prev = history[-1]
            history.append(state.L)
            if (k >= 1 or warm) and settled(state.L, prev, opts.tol):
                converged, stop = True, "relative_change"
            if report(iterations, state.L, 0.0, True) and not converged:
                stop = "callback"
            if stop != "max_iterations":
                break
    except (SolverError, DivergenceError) as exc:
        if opts.guard == "off":
            raise
        return _PlainRun(state, history, False, stop, iterations, exc)
    return _PlainRun(state, history, converged, stop, iterations, None)


def _info(problem: OptimalControlProblem, limits: Limits, state: Iterate, stop: str,
          timer: PhaseTimer, opts: AicoOptions, guard: GuardInfo) -> AicoInfo:
    """The :class:`AicoInfo` record of the returned iterate."""
    X, U = state.X, state.U
    F = np.asarray(problem.dynamics.step(X[:-1], U), dtype=np.float64).reshape(
        problem.T, problem.n_x)
    return AicoInfo(
        stop_reason=stop, timings=timer.timings(), calls=timer.calls(),
        task_cost=float(problem.cost.total(X, U)), penalty=limits.penalty(X, U),
        dynamics_defect=float(np.abs(F - X[1:]).max()), sweep=state.sweep,
        u_limit_active=int(np.sum(np.any((U > limits.u_high) | (U < limits.u_low), axis=1))),
        process_noise=state.Q, simulate=opts.simulate, eta=float(opts.eta), guard=guard,
    )


def aico(
    dynamics: Dynamics,
    cost: TrajectoryCost,
    x0: Any,
    *,
    X_init: ArrayLike | None = None,
    U_init: Any = None,
    u_low: ArrayLike | None = None,
    u_high: ArrayLike | None = None,
    torque_limit_weight: ArrayLike = 1e4,
    x_low: ArrayLike | None = None,
    x_high: ArrayLike | None = None,
    state_limit_weight: ArrayLike = 1e4,
    process_noise: ArrayLike = 1e-6,
    control_noise_std: ArrayLike | None = None,
    eta: float = 1.0,
    max_iter: int = 100,
    tol: float = 1e-6,
    simulate: Literal["linear", "nonlinear"] = "linear",
    prior_precision: float = 1e10,
    compute_beliefs: bool = True,
    guard: Literal["off", "on_failure", "always"] = "off",
    proximal_weight: float = 1.0,
) -> Plan[AicoInfo]:
    """Plan with AICO from keyword arguments: :func:`solve_aico` of the problem they describe.

    ``aico(dynamics, cost, x0, X_init=X, U_init=U, u_low=lo, u_high=hi, x_low=xl, x_high=xh,
    **settings)`` is ``solve(OptimalControlProblem(dynamics, cost, x0, u_bounds=(lo, hi),
    x_bounds=(xl, xh)), AicoOptions(**settings), init=(X, U))``; the settings are the fields of
    :class:`~ocskills.control.aico.options.AicoOptions` (their meaning and valid ranges are
    documented there). ``X_init`` alone pairs with zero controls, ``U_init`` alone with ``x0``
    held constant.

    Returns
    -------
    Plan[AicoInfo]
        As :func:`solve_aico`.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad ``x0``, ``X_init``, ``U_init``.
    BoundsError
        A lower bound above its upper bound.
    ConfigError
        Bad settings (naming the field and its valid range), and as :func:`solve_aico`.
    DivergenceError, SolverError
        As :func:`solve_aico`.
    """
    problem = OptimalControlProblem(dynamics, cost, x0, u_bounds=(u_low, u_high),
                                    x_bounds=(x_low, x_high))
    options = AicoOptions(
        eta=eta, max_iter=max_iter, tol=tol, simulate=simulate, process_noise=process_noise,
        control_noise_std=control_noise_std, torque_limit_weight=torque_limit_weight,
        state_limit_weight=state_limit_weight, prior_precision=prior_precision,
        compute_beliefs=compute_beliefs, guard=guard, proximal_weight=proximal_weight)
    init: Init = None
    if X_init is not None:
        U = np.zeros((problem.T, problem.n_u)) if U_init is None else U_init
        init = (X_init, U)
    elif U_init is not None:
        init = U_init
    return solve_aico(problem, options, init)


def straight_path(
    x0: ArrayLike, via_states: ArrayLike, via_steps: ArrayLike, horizon: int
) -> FloatArray:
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
    if steps.shape != (G.shape[0],):
        raise ShapeError("via_steps (integers)", (G.shape[0],), steps.shape)
    if not np.issubdtype(steps.dtype, np.integer):
        raise ConfigError(f"via_steps must be integers, got {steps.dtype} values {steps.tolist()}")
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
