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
``mean_t max_i |k_{t,i}| / (|\bar u_{t,i}| + 1) < tol_grad`` (with ``mu < 1e-5``), the iteration
budget, or ``mu > mu_max`` (regularization overflow, not converged). A final backward pass at
the returned trajectory gives the gains, so the plan's law ``u_t = k_t + K_t x_t`` with
``k_t = \bar u_t - K_t \bar x_t`` reproduces the nominal trajectory on the model.

References: E. Todorov, W. Li, ACC 2005, doi:10.1109/ACC.2005.1469949; Y. Tassa, T. Erez,
E. Todorov, IROS 2012, doi:10.1109/IROS.2012.6386025; Y. Tassa, N. Mansard, E. Todorov,
ICRA 2014, doi:10.1109/ICRA.2014.6907001.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ocskills.control.costs.trajectory_cost import QuadraticModel, TrajectoryCost
from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.ilqg.backward import REG_TYPES, NoiseModel, checked_model, noise_terms
from ocskills.control.ilqg.forward import forward_pass, rollout_open_loop
from ocskills.control.ilqg.recursion import BackwardPass, backward_recursion
from ocskills.control.plan import Plan, affine_terms
from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray

DEFAULT_ALPHAS: tuple[float, ...] = tuple(float(a) for a in 10.0 ** np.linspace(0.0, -3.0, 11))


@dataclass(frozen=True)
class ILQGOptions:
    """Settings of :func:`ilqg` (defaults follow Tassa's ``iLQG.m`` where sensible).

    Attributes
    ----------
    max_iter : int
        Iteration budget.
    tol_fun : float
        Relative cost improvement below which the iteration has converged.
    tol_grad : float
        Normalized feed-forward size below which the iteration has converged.
    mu_init, mu_min, mu_max : float
        Initial, smallest non-zero and largest regularization (``mu`` drops to 0 once it
        falls to ``mu_min``). ``mu_init`` is small (Tassa's code starts at 1) so that a
        linear-quadratic problem is solved by the first, nearly exact Newton step.
    mu_factor : float
        Growth factor ``f > 1`` of the regularization schedule.
    reg_type : {"control", "state"}
        Regularize ``Q_uu`` (Tassa's code default) or ``V_xx'`` (Tassa 2012).
    alphas : tuple of float
        Step sizes of the backtracking line search, largest first.
    z_min : float
        Smallest accepted ratio of actual to expected improvement.
    parallel_line_search : bool
        Roll out several step sizes at once: all of them (one batched dynamics call per time
        step) for step-by-step dynamics, whose cost per call barely depends on the batch;
        for dynamics with a compiled step (:mod:`~ocskills.control.dynamics.compiled_dynamics`),
        whose cost grows with the batch, in growing batches (the largest step alone, the
        next two, the rest). The accepted step is the same either way (the first acceptable
        one in ``alphas``); ``False`` rolls them out one by one.
    max_state : float
        A line-search rollout whose state exceeds this magnitude counts as diverged.
    """

    max_iter: int = 100
    tol_fun: float = 1e-7
    tol_grad: float = 1e-5
    mu_init: float = 1e-6
    mu_min: float = 1e-6
    mu_max: float = 1e10
    mu_factor: float = 1.6
    reg_type: str = "control"
    alphas: tuple[float, ...] = DEFAULT_ALPHAS
    z_min: float = 0.0
    parallel_line_search: bool = True
    max_state: float = 1e8

    def __post_init__(self) -> None:
        if self.max_iter < 1:
            raise ConfigError(f"max_iter must be >= 1, got {self.max_iter}")
        if self.reg_type not in REG_TYPES:
            raise ConfigError(f"reg_type must be one of {REG_TYPES}, got {self.reg_type!r}")
        if not self.mu_factor > 1.0:
            raise ConfigError(f"mu_factor must be > 1, got {self.mu_factor}")
        if not 0.0 <= self.mu_init <= self.mu_max or self.mu_min < 0:
            raise ConfigError("need mu_min >= 0 and 0 <= mu_init <= mu_max")
        if not self.alphas or any(not 0.0 < a <= 1.0 for a in self.alphas):
            raise ConfigError(f"alphas must be a non-empty tuple in (0, 1], got {self.alphas}")
        if not self.max_state > 0:
            raise ConfigError(f"max_state must be > 0, got {self.max_state}")
        if self.tol_fun < 0 or self.tol_grad < 0:
            raise ConfigError("tol_fun and tol_grad must be >= 0")


@dataclass
class _Timer:
    seconds: dict[str, float] = field(
        default_factory=lambda: {"linearize": 0.0, "quadratize": 0.0, "backward": 0.0,
                                 "forward": 0.0})
    counts: dict[str, int] = field(
        default_factory=lambda: {"linearize": 0, "quadratize": 0, "backward": 0, "forward": 0})

    def add(self, key: str, start: float) -> None:
        self.seconds[key] += time.perf_counter() - start
        self.counts[key] += 1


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
    bp: BackwardPass, lo: FloatArray, hi: FloatArray, opts: ILQGOptions, timer: _Timer,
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
        Xb, Ub = forward_pass(dynamics, X, U, bp.k, bp.K, batch, lo, hi, opts.max_state)
        timer.add("forward", start)
        for i, alpha in enumerate(batch):
            J_new = accept(Xb[i], Ub[i], float(alpha))
            if J_new is not None:
                return Xb[i], Ub[i], J_new, float(alpha)
    return None


def _expand(dynamics: Dynamics, cost: TrajectoryCost, X: FloatArray, U: FloatArray,
            it: int, timer: _Timer) -> tuple[FloatArray, FloatArray, QuadraticModel]:
    start = time.perf_counter()
    try:
        A, B, _ = linearize_trajectory(dynamics, X, U)
    except DivergenceError as exc:
        raise DivergenceError(f"iLQG iteration {it}: {exc}") from exc
    timer.add("linearize", start)
    start = time.perf_counter()
    model = cost.quadratize(X, U)
    timer.add("quadratize", start)
    if not all(np.all(np.isfinite(np.asarray(v))) for v in model):
        raise DivergenceError(
            f"iLQG iteration {it}: the cost derivatives along the trajectory are not finite")
    # checked once per expansion: the backward passes below take the arrays unchecked
    return A, B, checked_model(model, U.shape[0], X.shape[1], U.shape[1])


def _backward(A: FloatArray, B: FloatArray, model: QuadraticModel, U: FloatArray,
              lo: FloatArray, hi: FloatArray, mu: float, dmu: float, opts: ILQGOptions,
              noise: NoiseModel | None, k_warm: FloatArray | None, timer: _Timer,
              ) -> tuple[BackwardPass | None, float, float]:
    """Backward pass, raising ``mu`` until it succeeds; ``None`` on regularization overflow.

    Every input is already validated (``A, B`` by the linearization, the model by
    :func:`_expand`, ``U`` and the limits by :func:`ilqg`), so this calls the unchecked
    recursion of :func:`~ocskills.control.ilqg.backward.backward_pass`.
    """
    terms = noise_terms(noise)
    while True:
        start = time.perf_counter()
        bp = backward_recursion(A, B, model, U, lo, hi, mu, opts.reg_type, k_warm, *terms)
        timer.add("backward", start)
        if bp.failed_step is None:
            return bp, mu, dmu
        dmu = max(dmu * opts.mu_factor, opts.mu_factor)
        mu = max(mu * dmu, opts.mu_min)
        if mu > opts.mu_max:
            return None, mu, dmu


def _check_inputs(dynamics: Dynamics, cost: TrajectoryCost, x0: Any, U0: Any, u_low: Any,
                  u_high: Any) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    n_x, n_u, T = int(dynamics.n_x), int(dynamics.n_u), int(cost.horizon)
    x = check_array("x0", x0, (n_x,))
    U = check_array("U0", U0, (None, n_u))
    if U.shape[0] != T:
        raise ShapeError("U0 (initial controls, one row per step of the cost's horizon)",
                         (T, n_u), U.shape)
    lo_in = -np.inf if u_low is None else u_low
    hi_in = np.inf if u_high is None else u_high
    lo, hi = check_bounds("control", np.broadcast_to(np.asarray(lo_in, float), (n_u,))
                          if np.ndim(lo_in) == 0 else lo_in,
                          np.broadcast_to(np.asarray(hi_in, float), (n_u,))
                          if np.ndim(hi_in) == 0 else hi_in)
    if lo.shape != (n_u,):
        raise ShapeError("u_low", (n_u,), lo.shape)
    return x, np.clip(U, lo, hi), lo.copy(), hi.copy()


def ilqg(
    dynamics: Dynamics,
    cost: TrajectoryCost,
    x0: Any,
    U0: Any,
    u_low: Any = None,
    u_high: Any = None,
    *,
    options: ILQGOptions | None = None,
    noise: NoiseModel | None = None,
) -> Plan:
    """Plan with iLQG from ``x0``, starting from the controls ``U0``.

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
        iLQG noise model; multiplicative control noise changes the plan, every part raises
        the expected cost ``plan.info["expected_cost"]``.

    Returns
    -------
    Plan
        Nominal ``x, u``, gains ``K`` and ``k = u - K x`` (``u_t = k_t + K_t x_t``), the
        deterministic cost, the cost history and ``info`` with ``stop_reason``,
        ``mu_history``, ``alpha_history`` (NaN: step rejected), ``gradient_norm``,
        ``expected_improvement``, ``free`` (T, n_u) bool, ``timings`` (seconds spent in
        ``linearize``, ``quadratize``, ``backward``, ``forward``), ``counts`` (calls of each)
        and, with a noise model, ``expected_cost``.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad ``x0``, ``U0`` or limits.
    BoundsError
        ``u_low > u_high`` somewhere.
    DivergenceError
        Non-finite states or costs of the initial rollout, or non-finite derivatives along
        an accepted trajectory (the message names the iteration).
    """
    opts = ILQGOptions() if options is None else options
    x0a, U, lo, hi = _check_inputs(dynamics, cost, x0, U0, u_low, u_high)
    nz = None if noise is None else noise.checked(int(dynamics.n_x), int(dynamics.n_u))
    timer = _Timer()
    start = time.perf_counter()
    try:
        X = rollout_open_loop(dynamics, x0a, U)
    except DivergenceError as exc:
        raise DivergenceError(f"iLQG iteration 0 (initial rollout): {exc}") from exc
    timer.add("forward", start)
    J = cost.total(X, U) if np.all(np.isfinite(X)) else float("nan")
    if not np.isfinite(J):
        raise DivergenceError("iLQG iteration 0: the initial rollout has non-finite states or "
                              "cost; choose other initial controls U0")
    mu, dmu = float(opts.mu_init), 1.0
    history, mus, alphas, gnorms, expected = [J], [], [], [], []
    stop, converged, it = "max_iterations", False, 0
    bp: BackwardPass | None = None
    A, B, model = _expand(dynamics, cost, X, U, 0, timer)
    changed = False
    for it in range(1, opts.max_iter + 1):  # noqa: B007 - `it` is reported
        if changed:
            A, B, model = _expand(dynamics, cost, X, U, it, timer)
            changed = False
        new_bp, mu, dmu = _backward(A, B, model, U, lo, hi, mu, dmu, opts, nz,
                                    None if bp is None else bp.k, timer)
        if new_bp is None:
            stop = "regularization_overflow"
            break
        bp = new_bp
        mus.append(mu)
        gnorm = float(np.mean(np.max(np.abs(bp.k) / (np.abs(U) + 1.0), axis=1)))
        gnorms.append(gnorm)
        expected.append(float(-(bp.dV[0] + bp.dV[1])))
        J_old = J + 0.5 * float(np.sum(bp.noise_weights * U**2))
        found = _line_search(dynamics, cost, X, U, J_old, bp, lo, hi, opts, timer)
        if found is not None:
            X, U, J_pen, alpha = found
            J = cost.total(X, U)
            changed = True
            alphas.append(alpha)
            dmu = min(dmu / opts.mu_factor, 1.0 / opts.mu_factor)
            mu = mu * dmu if mu > opts.mu_min else 0.0
            if J_old - J_pen < opts.tol_fun * abs(J_old):
                stop, converged = "relative_improvement", True
        else:
            alphas.append(float("nan"))
            dmu = max(dmu * opts.mu_factor, opts.mu_factor)
            mu = max(mu * dmu, opts.mu_min)
            if mu > opts.mu_max:
                stop = "regularization_overflow"
        history.append(J)
        if not converged and gnorm < opts.tol_grad and mu < 1e-5:
            stop, converged = "gradient", True
        if converged or stop == "regularization_overflow":
            break
    if changed:
        A, B, model = _expand(dynamics, cost, X, U, it, timer)
        final, mu, dmu = _backward(A, B, model, U, lo, hi, mu, dmu, opts, nz,
                                   None if bp is None else bp.k, timer)
        bp = final if final is not None else bp
    K = np.zeros((U.shape[0], U.shape[1], X.shape[1])) if bp is None else bp.K
    info: dict[str, Any] = {
        "stop_reason": stop, "mu_history": tuple(mus), "alpha_history": tuple(alphas),
        "gradient_norm": tuple(gnorms), "expected_improvement": tuple(expected),
        "free": None if bp is None else bp.free, "timings": dict(timer.seconds),
        "counts": dict(timer.counts), "mu": mu,
    }
    if nz is not None and bp is not None:
        info["expected_cost"] = (J + 0.5 * float(np.sum(bp.noise_weights * U**2))
                                 + bp.noise_constant)
    return Plan(x=X, u=U, K=K, k=affine_terms(K, X, U), cost=float(J),
                cost_history=tuple(history), converged=converged, iterations=it,
                u_low=lo, u_high=hi, info=info)
