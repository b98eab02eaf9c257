r"""Building blocks of the ``ch8-viapoint`` experiment (thesis ch. 8.3.1).

Both primitives are time-varying affine laws ``u_t = k_t + K_t x_t`` on the (exactly linear)
via-point point mass, so every evaluation here is batched
(:func:`~ocskills.movement.pmp.evaluation.simulate_affine_policy`) and the cost of a policy's
*expected* return is computed exactly (moment propagation,
:func:`~ocskills.movement.pmp.evaluation.expected_affine_policy_cost`), which the learning
curves use instead of a noisy estimate:

- PMP: AICO's feedback law of the intrinsic cost of ``theta`` (eq. (8.5));
- DMP (Pastor form, Table 8.2) tracked by the PD law of the ch. 8 appendix,
  ``u_t = k_pos (y_t - phi_t) + k_vel (yd_t - phi_dot_t)``: ``K_t = -[k_pos, k_vel]``,
  ``k_t = k_pos y_t + k_vel yd_t`` (:mod:`ocskills.movement.dmp.affine_law`).

How the DMP is read is a :class:`DmpReading` held by the setup: the default is the thesis'
literal reading (centers equally spaced in phase, no feed-forward); ``spacing="time"`` puts the
centers equally spaced in time, ``feedforward=True`` adds the DMP's acceleration to the PD law
(``k_t += ydd_t``, the inverse-dynamics form of Peters et al. 2008). Every DMP path (the best
DMP, DMP-CMA, DMP-PI2, the generalization) reads it from the setup.

The extrinsic cost is evaluated with :func:`~ocskills.movement.pmp.viapoint.viapoint_lqg_cost`,
which equals the task's ``C(tau)`` for every trajectory (tested against ``tasks.rollout``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.core.exceptions import ConfigError, OcskillsError
from ocskills.core.shapes import FloatArray
from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    AveragedEvaluator,
    BoxSpace,
    RolloutEvaluator,
    SearchResult,
    StepOutcome,
    optimize,
)
from ocskills.movement import (
    VIAPOINT_DMP_CONFIG,
    DmpConfig,
    PlanningMovementPrimitive,
    dmp_parameter_bounds,
    dmp_rollout,
    forcing_features,
    imitate,
    phase,
    pmp_aico_options,
    viapoint_lqg_cost,
)
from ocskills.movement.dmp.affine_law import dmp_affine_law, pd_affine_law
from ocskills.movement.dmp.primitive import BASIS_SPACINGS
from ocskills.movement.pmp.evaluation import AffineLawEvaluator
from ocskills.movement.pmp.failures import PLAN_FAILURES
from ocskills.movement.pmp.viapoint_cost import ViaPointCost
from ocskills.tasks import make_task
from ocskills.tasks.viapoint import ViaPointTask

#: Cost given to a parameter vector whose plan fails (AICO divergence): larger than any cost of
#: a reasonable policy, finite so that rank-based updates stay defined.
FAILURE_COST = 1e8
N_BASIS = VIAPOINT_DMP_CONFIG.n_basis
#: Budget keys of the DMP reading and their defaults (the thesis' literal reading).
DMP_READING_KEYS = {"dmp_spacing": "phase", "dmp_feedforward": False}


@dataclass(frozen=True)
class DmpReading:
    """How the via-point DMP of Table 8.2 is read and tracked.

    Attributes
    ----------
    spacing : {"phase", "time"}
        Basis centers equally spaced in phase (the appendix's text, the default) or in time.
    feedforward : bool
        Track with ``u_t = ydd_t + k_pos (y_t - phi_t) + k_vel (yd_t - phid_t)`` (Peters et al.
        2008's inverse-dynamics form) instead of the appendix's PD law without ``ydd_t``.
    """

    spacing: str = "phase"
    feedforward: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.feedforward, bool):
            raise ConfigError(f"dmp_feedforward must be true or false, got {self.feedforward!r}")
        if self.spacing not in BASIS_SPACINGS:
            raise ConfigError(f"dmp_spacing must be one of {BASIS_SPACINGS}, got {self.spacing!r}")

    @property
    def config(self) -> DmpConfig:
        """Table 8.2 with this reading's basis spacing."""
        return replace(VIAPOINT_DMP_CONFIG, spacing=self.spacing)

    @classmethod
    def from_budget(cls, config: Mapping[str, Any]) -> DmpReading:
        """The reading of a budget's ``dmp_spacing`` and ``dmp_feedforward`` (defaults: literal)."""
        return cls(config.get("dmp_spacing", DMP_READING_KEYS["dmp_spacing"]),
                   config.get("dmp_feedforward", DMP_READING_KEYS["dmp_feedforward"]))

    def as_dict(self) -> dict[str, Any]:
        """``{"dmp_spacing": ..., "dmp_feedforward": ...}`` (JSON-able)."""
        return {"dmp_spacing": self.spacing, "dmp_feedforward": self.feedforward}


@dataclass
class ViaPointSetup:
    """The task, its exact linear model, its cost and the PMP of one target.

    Attributes
    ----------
    task : ViaPointTask
    A, B, c : ndarray
        The dynamics ``x_{t+1} = A_t x_t + B_t u_t + c_t`` (exact: the ZOH double integrator).
    cost : ViaPointCost
        The extrinsic cost of ch. 8.3.1 as a via-point cost (equal to ``C(tau)``).
    pmp : PlanningMovementPrimitive
        N = 2 PMP with the bounds of Table 8.4.
    dmp : DmpReading
        How the DMP is read (default: the thesis' literal reading).
    """

    task: ViaPointTask
    A: FloatArray
    B: FloatArray
    c: FloatArray
    cost: ViaPointCost
    pmp: PlanningMovementPrimitive
    dmp: DmpReading = DmpReading()

    @property
    def sigma(self) -> float:
        """Control noise standard deviation [m/s^2]."""
        return float(self.task.noise_std)

    @property
    def x0(self) -> FloatArray:
        """Initial state."""
        return np.array(self.task.x0, dtype=np.float64)

    @cached_property
    def evaluator(self) -> AffineLawEvaluator:
        """The compiled evaluation of laws on ``A, B, c`` from ``x0`` with the extrinsic cost."""
        c = self.cost
        return AffineLawEvaluator(self.A, self.B, self.c, self.x0, c.state_weights, c.x_ref,
                                  c.control_weights)


def make_setup(target: float = 1.0, via_point: float = -0.2,
               dmp: DmpReading | None = None, running_state_cost: bool = True) -> ViaPointSetup:
    """The via-point task of ch. 8.3.1 (sigma = 20) towards ``target``, DMP read as ``dmp``.

    ``running_state_cost`` is the PMP's option (:class:`~ocskills.movement.pmp.primitive.
    PlanningMovementPrimitive`): eq. (8.3)'s state cost at every step of a phase, or only at the
    via-points.
    """
    task = make_task("viapoint-1d", target=float(target), via_point=float(via_point))
    if not isinstance(task, ViaPointTask):  # pragma: no cover - registry guarantees it
        raise OcskillsError("viapoint-1d is not a ViaPointTask")
    T = task.horizon
    A, B, c = linearize_trajectory(task.dynamics, np.zeros((T + 1, 2)), np.zeros((T, 1)))
    pmp = PlanningMovementPrimitive(task.dynamics, np.array(task.x0), [task.target], horizon=T,
                                    options=pmp_aico_options(compute_beliefs=False),
                                    running_state_cost=running_state_cost)
    return ViaPointSetup(task, A, B, c, viapoint_lqg_cost(task), pmp,
                         DmpReading() if dmp is None else dmp)


# -- affine laws of the two primitives -------------------------------------------------------
def pmp_law(setup: ViaPointSetup, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(K, k)`` of the PMP of ``theta`` (AICO's plan)."""
    plan = setup.pmp.plan(theta)
    return plan.K, plan.k


def dmp_desired(
    weights: ArrayLike, setup: ViaPointSetup, weight_noise: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Desired ``y, yd, ydd`` (T + 1,) of the via-point DMP (Table 8.2, read as ``setup.dmp``)."""
    traj = dmp_rollout(np.asarray(weights, dtype=float).reshape(1, N_BASIS), [setup.x0[0]],
                       [setup.task.target], setup.dmp.config, setup.task.dt,
                       setup.task.horizon, weight_noise=weight_noise)
    return traj.y[:, 0], traj.yd[:, 0], traj.ydd[:, 0]


def dmp_law(setup: ViaPointSetup, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(K, k)`` of the DMP of ``theta = [w_1..w_10, k_pos, k_vel]`` (Table 8.3).

    :func:`~ocskills.movement.dmp.affine_law.dmp_affine_law` from the task's start to its
    target, read as ``setup.dmp``.
    """
    return dmp_affine_law(theta, setup.dmp.config, setup.x0[0], setup.task.target,
                          setup.task.dt, setup.task.horizon, setup.dmp.feedforward)


# -- costs -----------------------------------------------------------------------------------
def rollout_costs(setup: ViaPointSetup, K: FloatArray, k: FloatArray,
                  noise: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Extrinsic costs (n,) and positions (n, T + 1) of roll-outs with ``noise`` (n, T, 1)."""
    costs, X = setup.evaluator.rollout_costs(K, k, noise)
    return costs, X[:, :, 0]


def step_costs(setup: ViaPointSetup, K: FloatArray, k: FloatArray,
               noise: FloatArray) -> tuple[FloatArray, float]:
    """Per-step costs (T,) and final cost of one roll-out (for PI2)."""
    X, U = setup.evaluator.rollouts(K, k, noise[None])
    c = setup.cost
    per = np.sum(c.state_weights * (X[0] - c.x_ref) ** 2, axis=1)
    per[:-1] += np.sum(c.control_weights * U[0] ** 2, axis=1)
    return per[:-1], float(per[-1])


def expected_cost(setup: ViaPointSetup, K: FloatArray, k: FloatArray, noisy: bool) -> float:
    """Exact ``E[C]`` of the law (with the task's noise if ``noisy``)."""
    return setup.evaluator.expected_cost(K, k, setup.sigma if noisy else 0.0)


def evaluate_law(setup: ViaPointSetup, K: FloatArray, k: FloatArray, n: int,
                 rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
    """Costs (n,) and positions (n, T + 1) of ``n`` noisy roll-outs."""
    noise = rng.standard_normal((n, setup.task.horizon, 1)) * setup.sigma
    return rollout_costs(setup, K, k, noise)


# -- learners --------------------------------------------------------------------------------
#: ``law(setup, theta) -> (K, k)``: the affine feedback law of a parameter vector
#: (:func:`pmp_law`, :func:`dmp_law`).
Law = Callable[[ViaPointSetup, FloatArray], tuple[FloatArray, FloatArray]]


def _safe_law(
    law: Law, setup: ViaPointSetup, theta: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    try:
        return law(setup, theta)
    except PLAN_FAILURES:
        return None


def law_batch_cost(
    setup: ViaPointSetup, law: Law, noisy: bool
) -> Callable[[FloatArray, np.random.Generator, int], FloatArray]:
    """``batch(params (n, dim), rng, n_rollouts) -> costs (n, n_rollouts)`` of the law.

    Roll-outs noise-free unless ``noisy``; FAILURE_COST where the law fails or above it.
    """
    T = setup.task.horizon

    def batch(params: FloatArray, rng: np.random.Generator, n_rollouts: int) -> FloatArray:
        out = np.full((params.shape[0], n_rollouts), FAILURE_COST)
        noise = rng.standard_normal((params.shape[0], n_rollouts, T, 1)) * setup.sigma
        if not noisy:
            noise[:] = 0.0
        for j, theta in enumerate(params):
            Kk = _safe_law(law, setup, theta)
            if Kk is not None:
                out[j] = np.minimum(rollout_costs(setup, Kk[0], Kk[1], noise[j])[0],
                                    FAILURE_COST)
        return out

    return batch


def law_mean_cost(
    setup: ViaPointSetup, law: Law, noisy: bool
) -> Callable[[FloatArray], FloatArray]:
    """``mean_cost(params (1, dim)) -> (1,)``: exact ``E[C]`` of the law (FAILURE_COST if none)."""
    def mean_cost(params: FloatArray) -> FloatArray:
        Kk = _safe_law(law, setup, params[0])
        return np.array([FAILURE_COST if Kk is None
                         else expected_cost(setup, Kk[0], Kk[1], noisy)])

    return mean_cost


def pmp_space(setup: ViaPointSetup) -> BoxSpace:
    """Table 8.4 in search coordinates (log factors)."""
    return BoxSpace(setup.pmp.lower, setup.pmp.upper, setup.pmp.names)


def dmp_space() -> BoxSpace:
    """Table 8.3: ``w in [-100, 100]``, ``k_pos, k_vel in [0, 100]``."""
    lo, hi = dmp_parameter_bounds(1, N_BASIS)
    return BoxSpace(lo, hi, [f"w{i}" for i in range(N_BASIS)] + ["k_pos", "k_vel"])


def learn_cma(setup: ViaPointSetup, kind: str, noisy: bool, n_episodes: int, n_average: int,
              seed: int, mean: ArrayLike | None = None) -> SearchResult:
    """CMA-ES on the PMP (exploration 0.1) or the DMP (0.05).

    The search starts from the box center (ch. 8.3.1) or from ``mean`` (clipped into the box).
    """
    law = pmp_law if kind == "pmp" else dmp_law
    space = pmp_space(setup) if kind == "pmp" else dmp_space()
    rate = 0.1 if kind == "pmp" else 0.05
    evaluator = AveragedEvaluator(batch_cost=law_batch_cost(setup, law, noisy),
                                  n_rollouts=n_average if noisy else 1, seed=seed + 1,
                                  space=space)
    m0 = None if mean is None else space.clip(np.asarray(mean, dtype=float))
    search = CMAES(space, m0, exploration_rate=rate, seed=seed)
    return optimize(search, evaluator, n_episodes=n_episodes,
                    mean_evaluate=law_mean_cost(setup, law, noisy))


def dmp_step_rollout(
    setup: ViaPointSetup, noisy: bool
) -> Callable[[FloatArray, np.random.Generator], StepOutcome]:
    """Step-based roll-outs of the DMP: step ``t`` runs with the parameters ``step_params[t]``.

    ``rollout_fn(step_params (T, 12), rng) -> StepOutcome`` integrates the DMP with the weights
    of each step (zero base + per-step weights, eq. (9.3)) and tracks it with that step's gains;
    the task's control noise only if ``noisy``. The basis activations are the forcing features
    (T, 10) and ones for the two gains.
    """
    T, dt = setup.task.horizon, setup.task.dt
    cfg = setup.dmp.config
    feats = forcing_features(phase(np.arange(T) * dt, cfg.alpha_s, cfg.tau), cfg.centers,
                             cfg.widths)  # (T, K)
    basis = np.hstack([feats, np.ones((T, 2))])

    def rollout_fn(step_params: FloatArray, rng: np.random.Generator) -> StepOutcome:
        # step t integrates the DMP with the weights theta_w + eps_t (zero base + per-step noise)
        y, yd, ydd = dmp_desired(np.zeros(N_BASIS), setup,
                                 weight_noise=step_params[:, None, :N_BASIS])
        K, k = pd_affine_law(y, yd, step_params[:, N_BASIS], step_params[:, N_BASIS + 1], T,
                             ydd if setup.dmp.feedforward else None)
        noise = rng.standard_normal((T, 1)) * setup.sigma * float(noisy)
        q, final = step_costs(setup, K, k, noise)
        return StepOutcome(q, final, basis)

    return rollout_fn


def learn_pi2(setup: ViaPointSetup, noisy: bool, n_iterations: int, seed: int,
              exploration_rate: float = 0.05) -> SearchResult:
    """PI2 on the DMP: step-based noise on the weights (and gains), one roll-out per sample."""
    space = dmp_space()
    search = PI2(space, setup.task.horizon, exploration_rate=exploration_rate, popsize=10,
                 n_reuse=5, decay=0.99, noise="step", blocks=[list(range(N_BASIS))], seed=seed)
    return optimize(search, RolloutEvaluator(dmp_step_rollout(setup, noisy), seed=seed + 1),
                    n_iterations=n_iterations,
                    mean_evaluate=law_mean_cost(setup, dmp_law, noisy))


# -- the best DMP: imitation of the optimal PMP's mean, optimized gains --------------------------
def imitate_mean(setup: ViaPointSetup, mean_positions: FloatArray) -> FloatArray:
    """DMP weights (10,) fitted to a mean trajectory (goal: the task's target)."""
    res = imitate(mean_positions[:, None], setup.task.dt, setup.dmp.config,
                  goals=[[setup.task.target]])
    return np.asarray(res.weights[0])


def closed_loop_demonstration(setup: ViaPointSetup, q: FloatArray, qd: FloatArray,
                              u: FloatArray, k_pos: float, k_vel: float) -> FloatArray:
    r"""Desired positions that make the PD law reproduce the mean ``(q, qd, u)`` (T + 1,).

    The PD law has no feed-forward term, so the desired trajectory must lead the mean:
    ``k_pos e + k_vel e_dot = u_t`` for the offset ``e = y - q`` (``e_0 = 0``, explicit Euler;
    ``k_vel = 0`` gives ``e = u / k_pos``). With the feed-forward reading
    (``setup.dmp.feedforward``) the law follows its own desired trajectory and the
    demonstration is the mean ``q`` itself.
    """
    if setup.dmp.feedforward:
        return np.array(q, dtype=float)
    T, dt = setup.task.horizon, setup.task.dt
    e = np.zeros(T + 1)
    for t in range(T):
        if k_vel > 0:
            e[t + 1] = e[t] + dt * (u[t] - k_pos * e[t]) / k_vel
        else:
            e[t + 1] = u[min(t + 1, T - 1)] / max(k_pos, 1e-9)
    return q + e


def optimize_gains(setup: ViaPointSetup, weights: FloatArray | None, n_episodes: int,
                   n_average: int, seed: int, mean: tuple[FloatArray, FloatArray, FloatArray]
                   | None = None) -> tuple[FloatArray, FloatArray, SearchResult]:
    """CMA-ES over ``k_pos, k_vel in [0, 100]`` (Table 8.3) of an imitated DMP under noise.

    With ``weights`` the DMP shape is fixed (imitation of the mean positions); with
    ``weights=None`` and ``mean = (q, qd, u)`` the weights are re-fitted for every candidate
    pair of gains to :func:`closed_loop_demonstration` (imitation of the closed-loop mean).

    Returns
    -------
    weights (10,), gains (2,), SearchResult
    """
    def shape(gains: FloatArray) -> FloatArray:
        if weights is not None:
            return weights
        if mean is None:
            raise OcskillsError("optimize_gains needs weights or the mean (q, qd, u)")
        demo = closed_loop_demonstration(setup, *mean, float(gains[0]), float(gains[1]))
        return imitate_mean(setup, demo)

    def law(s: ViaPointSetup, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
        return dmp_law(s, np.concatenate([shape(gains), gains]))

    space = BoxSpace([0.0, 0.0], [100.0, 100.0], ["k_pos", "k_vel"])
    evaluator = AveragedEvaluator(batch_cost=law_batch_cost(setup, law, True),
                                  n_rollouts=n_average, seed=seed + 1, space=space)
    res = optimize(CMAES(space, exploration_rate=0.1, seed=seed), evaluator,
                   n_episodes=n_episodes, mean_evaluate=law_mean_cost(setup, law, True))
    return shape(res.mean), res.mean, res


def refine_exact(setup: ViaPointSetup, theta0: ArrayLike, n_evaluations: int,
                 seed: int) -> tuple[FloatArray, float]:
    """Best DMP near ``theta0``: CMA-ES (exploration 0.05) on the *exact* expected cost.

    An analysis tool for "the best available DMP" (Fig. 8.3), not a learner: the objective is
    the moment-propagated ``E[C]`` under the task's noise, no roll-outs are counted. Returns the
    best parameters (12,) and their expected cost.
    """
    space = dmp_space()
    mean_cost = law_mean_cost(setup, dmp_law, True)

    def evaluate(params: FloatArray) -> FloatArray:
        return np.array([mean_cost(p[None])[0] for p in params])

    res = optimize(CMAES(space, space.clip(np.asarray(theta0, dtype=float)),
                         exploration_rate=0.05, seed=seed), evaluate, n_episodes=n_evaluations)
    return res.best_params, float(res.best_cost)
