r"""Iterative LQG (Todorov & Li 2005) with box control limits (Tassa, Mansard & Todorov 2014).

Each iteration

1. linearizes the dynamics along the nominal trajectory ``(\bar x_t, \bar u_t)`` (one batched
   Jacobian call, :func:`~ocskills.control.dynamics.linearize.linearize_trajectory`) and expands
   the cost
   (one batched ``quadratize`` call);
2. runs the box-constrained, regularized backward pass
   (:func:`~ocskills.control.ilqg.backward.backward_pass`) for the feed-forward steps ``k_t`` and
   the gains ``K_t``; a non-positive-definite ``\tilde Q_{uu}`` raises the regularization
   ``mu`` and repeats;
3. runs the forward pass for step sizes ``alpha`` in ``options.alphas`` (backtracking),

   .. math:: \hat u_t = \operatorname{clip}\big(\bar u_t + \alpha k_t
             + K_t (\hat x_t - \bar x_t), lo, hi\big), \qquad \hat x_{t+1} = f(\hat x_t, \hat u_t),

   and accepts the first candidate whose actual-to-expected improvement ratio
   ``z = (J - \hat J) / (-\alpha dV_0 - \alpha^2 dV_1)`` exceeds ``z_min``;
4. adapts ``mu`` with Tassa's schedule: on success ``delta <- min(delta / f, 1 / f)``,
   ``mu <- mu delta`` (and 0 once ``mu <= mu_min``); on failure ``delta <- max(delta f, f)``,
   ``mu <- max(mu delta, mu_min)``.

It stops on a small relative improvement ``(J - \hat J) < tol_fun |J|``, a small gradient
``mean_t max_i |k_{t,i}| / (|\bar u_{t,i}| + 1) < tol_grad`` (while ``mu < gradient_mu_max``),
the iteration budget, ``mu > mu_max`` (regularization overflow, not converged) or at the
callback's request. A final backward pass at the returned trajectory gives the gains (if it
fails, the previous ones are kept and ``info.gains_current`` is false), so the plan's law
``u_t = k_t + K_t x_t`` with ``k_t = \bar u_t - K_t \bar x_t`` reproduces the nominal
trajectory on the model.

References: E. Todorov, W. Li, ACC 2005, doi:10.1109/ACC.2005.1469949; Y. Tassa, T. Erez,
E. Todorov, IROS 2012, doi:10.1109/IROS.2012.6386025; Y. Tassa, N. Mansard, E. Todorov,
ICRA 2014, doi:10.1109/ICRA.2014.6907001.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import QuadraticModel, TrajectoryCost
from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.backward import NoiseModel, checked_model, noise_terms
from ocskills.control.ilqg.forward import forward_pass, rollout_open_loop
from ocskills.control.ilqg.info import ILQGInfo
from ocskills.control.ilqg.options import DEFAULT_ALPHAS, ILQGOptions
from ocskills.control.ilqg.recursion import BackwardPass, backward_recursion
from ocskills.control.info import (
    IterationCallback,
    IterationRecord,
    PhaseTimer,
    stop_requested,
    timings_since,
)
from ocskills.control.plan import Plan, affine_terms
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.warm_start import Init, warm_start
from ocskills.core.exceptions import ConfigError, DivergenceError
from ocskills.core.protocols import Dynamics
from ocskills.core.types import FloatArray

__all__ = ["DEFAULT_ALPHAS", "ILQGOptions", "NoiseModel", "ilqg", "line_search_batches",
           "solve_ilqg"]


def raise_regularization(mu: float, dmu: float, opts: ILQGOptions) -> tuple[float, float]:
    """Tassa's schedule after a failure (step 4): raise ``delta`` and ``mu``.

    ``delta <- max(delta f, f)``, ``mu <- max(mu delta, mu_min)``; returns the new
    ``(mu, delta)``.
    """
    dmu = max(dmu * opts.mu_factor, opts.mu_factor)
    return max(mu * dmu, opts.mu_min), dmu


def lower_regularization(mu: float, dmu: float, opts: ILQGOptions) -> tuple[float, float]:
    """Tassa's schedule after a success (step 4): lower ``delta`` and ``mu``.

    ``delta <- min(delta / f, 1 / f)``, ``mu <- mu delta``; ``mu`` becomes 0 once it has
    fallen to ``mu_min``. Returns the new ``(mu, delta)``.
    """
    dmu = min(dmu / opts.mu_factor, 1.0 / opts.mu_factor)
    return (mu * dmu if mu > opts.mu_min else 0.0), dmu


def line_search_batches(alphas: FloatArray, parallel: bool, compiled: bool) -> list[FloatArray]:
    """Step sizes in the order and batches the line search rolls them out.

    One by one (``parallel`` off), all at once (step-by-step dynamics), or, for compiled
    rollouts whose cost is proportional to the batch size, growing batches
    ``[alpha_0], [alpha_1, alpha_2], [alpha_3, ...]``: usually ``alpha_0 = 1`` is accepted
    and costs one rollout instead of ``len(alphas)``. The order, and so the accepted step,
    is the same in every case.
    """
    if not parallel:
        return [alphas[i:i + 1] for i in range(alphas.size)]
    if not compiled:
        return [alphas]
    return [b for b in (alphas[:1], alphas[1:3], alphas[3:]) if b.size]


def _line_search(
    dynamics: Dynamics, cost: TrajectoryCost, X: FloatArray, U: FloatArray, J_old: float,
    bp: BackwardPass, lo: FloatArray, hi: FloatArray, opts: ILQGOptions, timer: PhaseTimer,
) -> tuple[FloatArray, FloatArray, float, float] | None:
    """First accepted ``(X, U, J, alpha)``; costs include the multiplicative-noise penalty."""

    def total(Xc: FloatArray, Uc: FloatArray) -> float:
        return cost.total(Xc, Uc) + 0.5 * float(np.sum(bp.noise_weights * Uc**2))

    def accept(Xc: FloatArray, Uc: FloatArray, alpha: float) -> float | None:
        if not (np.all(np.isfinite(Xc)) and np.all(np.isfinite(Uc))):
            return None
        J_new = total(Xc, Uc)
        if not np.isfinite(J_new):
            return None
        expected = -alpha * (bp.dV[0] + alpha * bp.dV[1])
        dcost = J_old - J_new
        z = dcost / expected if expected > 0 else float(np.sign(dcost))
        return J_new if z > opts.z_min else None

    for batch in line_search_batches(np.asarray(opts.alphas, dtype=np.float64),
                                     opts.parallel_line_search,
                                     compiled_dynamics(dynamics) is not None):
        start = time.perf_counter()
        Xb, Ub = forward_pass(dynamics, X, U, bp.k, bp.K, batch, lo, hi, opts.max_state,
                              opts.compiled)
        timer.add("forward", start)
        for i, alpha in enumerate(batch):
            J_new = accept(Xb[i], Ub[i], float(alpha))
            if J_new is not None:
                return Xb[i], Ub[i], J_new, float(alpha)
    return None


def _expand(dynamics: Dynamics, cost: TrajectoryCost, X: FloatArray, U: FloatArray,
            it: int, timer: PhaseTimer, compiled: bool,
            ) -> tuple[FloatArray, FloatArray, QuadraticModel]:
    start = time.perf_counter()
    try:
        A, B, _ = linearize_trajectory(dynamics, X, U, compiled)
    except DivergenceError as exc:
        raise DivergenceError(f"iLQG iteration {it}: {exc}") from exc
    timer.add("linearize", start)
    start = time.perf_counter()
    model = cost.quadratize(X, U)
    timer.add("cost_expansion", start)
    if not all(np.all(np.isfinite(np.asarray(v))) for v in model):
        raise DivergenceError(
            f"iLQG iteration {it}: the cost derivatives along the trajectory are not finite")
    # checked once per expansion: the backward passes below take the arrays unchecked
    return A, B, checked_model(model, U.shape[0], X.shape[1], U.shape[1])


def _backward(A: FloatArray, B: FloatArray, model: QuadraticModel, U: FloatArray,
              lo: FloatArray, hi: FloatArray, mu: float, dmu: float, opts: ILQGOptions,
              noise: NoiseModel | None, k_warm: FloatArray | None, timer: PhaseTimer,
              ) -> tuple[BackwardPass | None, float, float]:
    """Backward pass, raising ``mu`` until it succeeds; ``None`` on regularization overflow.

    Every input is already validated (``A, B`` by the linearization, the model by
    :func:`_expand`, ``U`` and the limits by :func:`solve_ilqg`), so this calls the unchecked
    recursion of :func:`~ocskills.control.ilqg.backward.backward_pass`.
    """
    terms = noise_terms(noise)
    while True:
        start = time.perf_counter()
        bp = backward_recursion(A, B, model, U, lo, hi, mu, opts.reg_type, k_warm, *terms,
                                compiled=opts.compiled)
        timer.add("backward", start)
        if bp.failed_step is None:
            return bp, mu, dmu
        mu, dmu = raise_regularization(mu, dmu, opts)
        if mu > opts.mu_max:
            return None, mu, dmu


def _initial_rollout(dynamics: Dynamics, cost: TrajectoryCost, x0: FloatArray, U: FloatArray,
                     timer: PhaseTimer) -> tuple[FloatArray, float]:
    """States (T + 1, n_x) and cost of the open-loop rollout of the initial controls.

    Raises
    ------
    DivergenceError
        Non-finite states or cost (iteration 0).
    """
    start = time.perf_counter()
    try:
        X = rollout_open_loop(dynamics, x0, U)
    except DivergenceError as exc:
        raise DivergenceError(f"iLQG iteration 0 (initial rollout): {exc}") from exc
    timer.add("forward", start)
    J = cost.total(X, U) if np.all(np.isfinite(X)) else float("nan")
    if not np.isfinite(J):
        raise DivergenceError("iLQG iteration 0: the initial rollout has non-finite states or "
                              "cost; choose other initial controls")
    return X, J


def _start(
    problem: OptimalControlProblem, opts: ILQGOptions, init: Init
) -> tuple[FloatArray, FloatArray, FloatArray, NoiseModel | None]:
    """Bounds ``lo``, ``hi``, the clipped initial controls and the checked noise model."""
    if problem.has_state_bounds:
        raise ConfigError("iLQG takes no state bounds; add them to the cost (e.g. "
                          "JointLimitCost) or plan with AicoOptions")
    lo, hi = problem.u_low.copy(), problem.u_high.copy()
    start_U = warm_start(problem, init).U
    U = np.clip(np.zeros((problem.T, problem.n_u)) if start_U is None else start_U, lo, hi)
    nz = None if opts.noise is None else opts.noise.checked(problem.n_x, problem.n_u)
    return lo, hi, U, nz


def _take_step(
    cost: TrajectoryCost, found: tuple[FloatArray, FloatArray, float, float] | None,
    X: FloatArray, U: FloatArray, J: float, J_old: float, mu: float, dmu: float,
    opts: ILQGOptions,
) -> tuple[FloatArray, FloatArray, float, float, float, float, str | None]:
    """Accept the line search's step (lower ``mu``) or reject it (raise ``mu``).

    Returns ``X, U, J, alpha, mu, dmu`` and the stop reason the step gives, if any
    (``"relative_improvement"`` or ``"regularization_overflow"``).
    """
    if found is None:
        mu, dmu = raise_regularization(mu, dmu, opts)
        return X, U, J, float("nan"), mu, dmu, ("regularization_overflow"
                                                 if mu > opts.mu_max else None)
    X, U, J_pen, alpha = found
    J = cost.total(X, U)
    mu, dmu = lower_regularization(mu, dmu, opts)
    small = J_old - J_pen < opts.tol_fun * abs(J_old)
    return X, U, J, alpha, mu, dmu, "relative_improvement" if small else None


def solve_ilqg(
    problem: OptimalControlProblem,
    options: ILQGOptions | None = None,
    init: Init = None,
    callback: IterationCallback | None = None,
) -> Plan[ILQGInfo]:
    """Plan ``problem`` with iLQG (module docstring); the box ``problem.u_bounds`` is kept.

    Parameters
    ----------
    problem : OptimalControlProblem
        Dynamics, cost, ``x0`` and control bounds; iLQG takes no state bounds.
    options : ILQGOptions, optional
        Iteration settings and noise model.
    init : Plan, array_like (T, n_u) or (X, U), optional
        Initial controls (clipped into the bounds): a plan's ``u``, the controls, or the
        ``U`` of a pair (iLQG rolls its trajectory out from ``x0``, so ``X`` is not used);
        default zero.
    callback : IterationCallback, optional
        Called after every iteration with an
        :class:`~ocskills.control.info.IterationRecord` (``regularization = mu`` of the
        backward pass, ``step = alpha``, NaN if rejected); returning ``True`` stops.

    Returns
    -------
    Plan[ILQGInfo]
        Nominal ``x, u``, gains ``K`` and ``k = u - K x`` (``u_t = k_t + K_t x_t``), the
        deterministic cost, the cost history and the :class:`~ocskills.control.ilqg.info.ILQGInfo`.

    Raises
    ------
    ConfigError
        The problem has state bounds.
    ShapeError, NonFiniteError
        Bad ``init``.
    DivergenceError
        Non-finite states or costs of the initial rollout, or non-finite derivatives along
        an accepted trajectory (the message names the iteration).
    """
    opts = ILQGOptions() if options is None else options
    dynamics, cost, x0a = problem.dynamics, problem.cost, problem.x0
    lo, hi, U, nz = _start(problem, opts, init)
    timer = PhaseTimer()
    X, J = _initial_rollout(dynamics, cost, x0a, U, timer)
    mu, dmu = float(opts.mu_init), 1.0
    trace = _Trace([J], [], [], [], [])
    stop, converged, it = "max_iterations", False, 0
    bp: BackwardPass | None = None
    current = False  # bp was computed at the current trajectory
    before = timer.timings()
    A, B, model = _expand(dynamics, cost, X, U, 0, timer, opts.compiled)
    changed = False
    for it in range(1, opts.max_iter + 1):  # noqa: B007 - `it` is reported
        if changed:
            A, B, model = _expand(dynamics, cost, X, U, it, timer, opts.compiled)
            changed = False
        new_bp, mu, dmu = _backward(A, B, model, U, lo, hi, mu, dmu, opts, nz,
                                    None if bp is None else bp.k, timer)
        if new_bp is None:
            stop = "regularization_overflow"
            stop_requested(callback, IterationRecord(it, J, mu, float("nan"), False,
                                                     timings_since(timer, before)))
            break
        bp, current = new_bp, True
        gnorm = trace.add_backward(mu, bp, U)
        J_old = J + 0.5 * float(np.sum(bp.noise_weights * U**2))
        found = _line_search(dynamics, cost, X, U, J_old, bp, lo, hi, opts, timer)
        X, U, J, alpha, mu, dmu, outcome = _take_step(cost, found, X, U, J, J_old, mu, dmu, opts)
        changed = found is not None
        current = not changed  # a step moved the trajectory away from bp
        trace.alphas.append(alpha)
        if outcome is not None:
            stop, converged = outcome, outcome == "relative_improvement"
        trace.history.append(J)
        if not converged and gnorm < opts.tol_grad and mu < opts.gradient_mu_max:
            stop, converged = "gradient", True
        record = IterationRecord(it, J, trace.mus[-1], trace.alphas[-1], found is not None,
                                 timings_since(timer, before))
        before = timer.timings()
        if converged or stop == "regularization_overflow":
            stop_requested(callback, record)
            break
        if stop_requested(callback, record):
            stop = "callback"
            break
    if changed:  # the gains at the returned trajectory
        A, B, model = _expand(dynamics, cost, X, U, it, timer, opts.compiled)
        final, mu, _ = _backward(A, B, model, U, lo, hi, mu, dmu, opts, nz,
                                 None if bp is None else bp.k, timer)
        if final is not None:
            bp, current = final, True
    return _plan(X, U, float(J), bp, current, nz is not None, stop, converged, it, lo, hi, mu,
                 timer, trace)


class _Trace(NamedTuple):
    """Per-iteration records of a solve: costs, ``mu``, ``alpha``, gradient norms, ``dV``."""

    history: list[float]
    mus: list[float]
    alphas: list[float]
    gnorms: list[float]
    expected: list[float]

    def add_backward(self, mu: float, bp: BackwardPass, U: FloatArray) -> float:
        """Record a backward pass: ``mu``, its gradient norm (returned) and ``-(dV_1 + dV_2)``.

        The gradient norm is ``mean_t max_i |k_ti| / (|u_ti| + 1)``.
        """
        gnorm = float(np.mean(np.max(np.abs(bp.k) / (np.abs(U) + 1.0), axis=1)))
        self.mus.append(mu)
        self.gnorms.append(gnorm)
        self.expected.append(float(-(bp.dV[0] + bp.dV[1])))
        return gnorm


def _plan(X: FloatArray, U: FloatArray, J: float, bp: BackwardPass | None, current: bool,
          noisy: bool, stop: str, converged: bool, it: int, lo: FloatArray, hi: FloatArray,
          mu: float, timer: PhaseTimer, trace: _Trace) -> Plan[ILQGInfo]:
    """The :class:`Plan` of the returned trajectory and the gains ``bp`` (at it if ``current``).

    With a noise model the expected cost adds ``1/2 sum w U^2`` and the noise constant of
    ``bp`` to the deterministic cost ``J`` (only if ``current``: ``bp``'s noise terms belong
    to its own trajectory).
    """
    K = np.zeros((U.shape[0], U.shape[1], X.shape[1])) if bp is None else bp.K
    expected_cost = None
    if noisy and bp is not None and current:
        expected_cost = (J + 0.5 * float(np.sum(bp.noise_weights * U**2)) + bp.noise_constant)
    info = ILQGInfo(
        stop_reason=stop, timings=timer.timings(), calls=timer.calls(),
        expected_cost=expected_cost, mu_history=tuple(trace.mus),
        alpha_history=tuple(trace.alphas), gradient_norm=tuple(trace.gnorms),
        expected_improvement=tuple(trace.expected), free=None if bp is None else bp.free,
        mu=mu, gains_current=current,
    )
    return Plan(x=X, u=U, K=K, k=affine_terms(K, X, U), cost=J,
                cost_history=tuple(trace.history), converged=converged, iterations=it,
                u_low=lo, u_high=hi, info=info)


def ilqg(
    dynamics: Dynamics,
    cost: TrajectoryCost,
    x0: Any,
    U0: Any,
    u_low: ArrayLike | None = None,
    u_high: ArrayLike | None = None,
    *,
    options: ILQGOptions | None = None,
    noise: NoiseModel | None = None,
) -> Plan[ILQGInfo]:
    """Plan with iLQG from ``x0``, starting from the controls ``U0``.

    The keyword form of ``solve(OptimalControlProblem(dynamics, cost, x0,
    u_bounds=(u_low, u_high)), options, init=U0)`` (:func:`solve_ilqg`).

    Parameters
    ----------
    dynamics : Dynamics
        Discrete dynamics with batched ``step`` and ``jacobians``.
    cost : TrajectoryCost
        Trajectory cost with horizon ``T`` (e.g. ``QuadraticCost``).
    x0 : array_like, shape (n_x,)
        Initial state.
    U0 : array_like, shape (T, n_u)
        Initial controls (clipped into the limits).
    u_low, u_high : array_like, shape (n_u,) or scalar, optional
        Control limits [control units]; default unbounded.
    options : ILQGOptions, optional
        Iteration settings.
    noise : NoiseModel, optional
        iLQG noise model (replaces ``options.noise``).

    Returns
    -------
    Plan[ILQGInfo]
        As :func:`solve_ilqg`.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad ``x0``, ``U0`` or limits.
    BoundsError
        ``u_low > u_high`` somewhere.
    DivergenceError
        As :func:`solve_ilqg`.
    """
    problem = OptimalControlProblem(dynamics, cost, x0, u_bounds=(u_low, u_high))
    opts = ILQGOptions() if options is None else options
    if noise is not None:
        opts = replace(opts, noise=noise)
    return solve_ilqg(problem, opts, init=U0)
