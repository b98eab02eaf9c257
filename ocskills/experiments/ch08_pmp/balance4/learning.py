r"""Learners and evaluations of the ``ch8-balance4`` experiment (thesis ch. 8.3.2).

- :func:`learn_pmp`: CMA-ES on the PMP parameters in the unit cube (exploration 0.1), each
  candidate planned once and executed in ``K`` noisy roll-outs; with ``learned_model=True`` the
  planner uses an :class:`~ocskills.learn.model_learning.LwrDynamics` model learned in parallel
  from every executed roll-out (ch. 8.2.3), seeded with a few random-torque roll-outs and refit
  after every CMA iteration (so every candidate of one iteration plans on the same model).
- :func:`learn_dmp_cma`: CMA-ES on the DMP parameters (Table 8.3 box, exploration 0.1).
- :func:`learn_dmp_pi2`: PI2 with step-based noise on weights and gains.
- :func:`evaluate_policy`: noisy roll-outs of one policy (symbolic or MuJoCo), with the
  summaries the figures need.

The learning curves record, per iteration, the episodes used and the mean cost of that
iteration's roll-outs (each candidate's cost is its ``K``-roll-out average).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ocskills.core.protocols import Policy
from ocskills.core.records import Rollout
from ocskills.core.shapes import FloatArray
from ocskills.experiments.ch08_pmp.balance4.policies import (
    DMP_DIM,
    N_BASIS,
    N_Q,
    Balance4Pmp,
    balance_dmp_config,
    make_dmp_policy,
    make_pi2_dmp_policy,
)
from ocskills.experiments.framework.budget import config_flag
from ocskills.learn.model_learning import LwrDynamics, finite_difference_velocities
from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    AveragedEvaluator,
    BoxSpace,
    IterationInfo,
    RolloutEvaluator,
    SearchResult,
    StepOutcome,
    optimize,
)
from ocskills.movement import (
    BALANCE_DMP_CONFIG,
    DmpConfig,
    dmp_parameter_bounds,
    forcing_features,
    phase,
)
from ocskills.tasks import rollout
from ocskills.tasks.balance4 import Balance4Push

#: LWR kernel bandwidths of ``[q (rad), qd (rad/s), u (Nm)]`` for the balancer's model.
#: Four times the first choice ``[0.15, 0.8, 10/60/60/30]``: AICO exploits the learned model
#: where it has no data, and wide kernels make it smoother there. Measured (push_model
#: "shoulder", F = 20 N s, default budget): the known-model PMP's theta planned on an LWR model
#: of 20 seed + 30 of its own noisy roll-outs kept balance in 0/10 roll-outs at 1x, 5/10 at 4x;
#: the learned-model PMP-CMA's final cost over 4 seeds was 13.6e3-47.4e3 (mean 30.2e3) at 1x,
#: 1.1e3-27.0e3 (mean 18.1e3, lower in every seed) at 4x; it still falls in most seeds.
LWR_BANDWIDTH = 4.0 * np.array([0.15] * 4 + [0.8] * 4 + [10.0, 60.0, 60.0, 30.0])


def curve_dict(result: SearchResult) -> dict[str, list[float]]:
    """Episodes and per-iteration mean cost of a search (JSON-able)."""
    c = result.curve
    return {"episodes": [int(e) for e in c.episodes], "cost": c.batch_mean.tolist(),
            "best": c.best_so_far.tolist()}


# -- PMP ---------------------------------------------------------------------------------------
class PmpCandidateCost:
    """``batch_cost(params, rng, K) -> (n, K)``: plan each candidate once, run ``K`` roll-outs.

    Executed trajectories are kept in :attr:`new_trajectories` (for model learning) and plan
    failures are counted in :attr:`failures`.
    """

    def __init__(self, pmp: Balance4Pmp, keep_trajectories: bool = False) -> None:
        self.pmp, self.keep = pmp, keep_trajectories
        self.failures = 0
        self.plans = 0
        self.new_trajectories: list[Any] = []

    def __call__(self, params: FloatArray, rng: np.random.Generator, k: int) -> FloatArray:
        """Costs (n, k) of ``k`` roll-outs of each candidate's plan."""
        out = np.empty((params.shape[0], k))
        for i, theta in enumerate(params):
            policy, planned = self.pmp.policy(theta)
            self.plans += 1
            self.failures += int(not planned)
            for j in range(k):
                r = rollout(self.pmp.task, policy, rng)
                out[i, j] = r.cost
                if self.keep:
                    self.new_trajectories.append(r.trajectory)
        return out


def add_to_model(model: LwrDynamics, trajectories: list[Any], dt: float) -> None:
    """Append the transitions ``([x_t, u_t], (x_{t+1} - x_t) / dt)`` and refit once."""
    for traj in trajectories:
        if traj.n_steps < 1:
            continue
        xd = finite_difference_velocities(traj.states, dt)
        model.add_samples(traj.states[:-1], traj.controls, xd, refit=False)
    model.refit()


def seed_model(model: LwrDynamics, task: Balance4Push, n_rollouts: int,
               rng: np.random.Generator) -> None:
    """Seed the model with random-torque roll-outs from the pushed state (held 50 ms)."""
    lo, hi = task.control_bounds
    trajs = []
    for _ in range(n_rollouts):
        hold = max(1, int(round(0.05 / task.dt)))
        n_blocks = -(-task.horizon // hold)
        u = rng.uniform(0.5 * lo, 0.5 * hi, size=(n_blocks, task.n_u))
        controls = np.repeat(u, hold, axis=0)[: task.horizon]
        trajs.append(rollout(task, controls, rng).trajectory)
    add_to_model(model, trajs, task.dt)


def learn_pmp(task: Balance4Push, config: Mapping[str, Any], seed: int,
              learned_model: bool = False) -> tuple[dict[str, Any], Balance4Pmp]:
    """CMA-ES over the PMP (module docstring).

    Returns the record (curve, final ``theta`` = the CMA mean, plan-failure counters) and the
    primitive (planning on the final learned model when ``learned_model``).
    """
    running = config_flag(config, "pmp_running_state_cost", True)
    pmp = Balance4Pmp(task, float(config["plan_dt"]), int(config["aico_iterations"]),
                      joint_limits=bool(config.get("aico_joint_limits", True)),
                      running_state_cost=running)
    model: LwrDynamics | None = None
    if learned_model:
        model = LwrDynamics(2 * N_Q, N_Q, pmp.plan_dt, LWR_BANDWIDTH)
        seed_model(model, task, int(config["model_seed_rollouts"]),
                   np.random.default_rng([seed, 7]))
        pmp = pmp.with_dynamics(model)
    space = BoxSpace(pmp.lower, pmp.upper)
    cost = PmpCandidateCost(pmp, keep_trajectories=learned_model)
    evaluate = AveragedEvaluator(batch_cost=cost, n_rollouts=int(config["rollouts_per_eval"]),
                                 seed=seed, space=space)
    search = CMAES(space, exploration_rate=0.1, seed=seed,
                   popsize=config.get("pmp_popsize"))

    def refit(info: IterationInfo) -> None:
        if model is not None:
            add_to_model(model, cost.new_trajectories, task.dt)
            cost.new_trajectories.clear()

    result = optimize(search, evaluate, n_iterations=int(config["pmp_iterations"]),
                      callback=refit)
    out: dict[str, Any] = {"curve": curve_dict(result), "theta": result.mean.tolist(),
                           "plan_failures": cost.failures, "plans": cost.plans}
    if model is not None:
        out["model_samples"] = int(model.n_samples)
    return out, pmp


# -- DMP ---------------------------------------------------------------------------------------
def dmp_space() -> BoxSpace:
    """Table 8.3 box of ``[w (40), k_pos (4), k_vel (4)]``."""
    lo, hi = dmp_parameter_bounds(N_Q, N_BASIS)
    return BoxSpace(lo, hi)


def dmp_initial_mean() -> FloatArray:
    """Initial DMP parameters: zero weights (learning from scratch), mid-range gains (50)."""
    lo, hi = dmp_parameter_bounds(N_Q, N_BASIS)
    m = 0.5 * (lo + hi)
    return np.asarray(m)


def learn_dmp_cma(task: Balance4Push, config: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """CMA-ES over the DMP parameters (exploration 0.1 of each range)."""
    tracker = str(config.get("dmp_tracker", "id"))
    dmp_config = balance_dmp_config(config)
    space = dmp_space()

    def episode(theta: FloatArray, rng: np.random.Generator) -> float:
        policy = make_dmp_policy(task, theta, tracker, dmp_config=dmp_config)
        return float(rollout(task, policy, rng).cost)

    evaluate = AveragedEvaluator(episode, n_rollouts=int(config["rollouts_per_eval"]),
                                 seed=seed, space=space)
    search = CMAES(space, dmp_initial_mean(), exploration_rate=0.1, seed=seed,
                   popsize=config.get("dmp_popsize"))
    result = optimize(search, evaluate, n_iterations=int(config["dmp_iterations"]))
    return {"curve": curve_dict(result), "theta": result.mean.tolist()}


def pi2_basis(task: Balance4Push, dmp_config: DmpConfig = BALANCE_DMP_CONFIG) -> FloatArray:
    """PI2 activations (T, 48): the DMP features ``phi(s_t)`` per DoF block, 1 for the gains."""
    cfg = dmp_config
    s = phase(np.arange(task.horizon) * task.dt, cfg.alpha_s, cfg.tau)
    phi = forcing_features(s, cfg.centers, cfg.widths)  # (T, K)
    return np.concatenate([np.tile(phi, (1, N_Q)), np.ones((task.horizon, 2 * N_Q))], axis=1)


def learn_dmp_pi2(task: Balance4Push, config: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """PI2 on the DMP (step-based noise on weights and gains; exploration 0.1, 10 roll-outs)."""
    dmp_config = balance_dmp_config(config)
    basis = pi2_basis(task, dmp_config)
    T = task.horizon

    def rollout_fn(step_params: FloatArray, rng: np.random.Generator) -> StepOutcome:
        r = rollout(task, make_pi2_dmp_policy(task, step_params, dmp_config), rng)
        q = np.zeros(T)
        q[: r.trajectory.n_steps] = r.trajectory.step_costs
        final = 0.0 if r.trajectory.terminated else task.final_cost(r.trajectory.states[-1])
        return StepOutcome(q, final, basis)

    blocks = [list(range(d * N_BASIS, (d + 1) * N_BASIS)) for d in range(N_Q)]
    search = PI2(dmp_space(), T, dmp_initial_mean(), exploration_rate=0.1,
                 popsize=int(config.get("pi2_popsize", 10)), blocks=blocks, seed=seed)
    evaluate = RolloutEvaluator(rollout_fn, seed=seed)
    result = optimize(search, evaluate, n_iterations=int(config["pi2_iterations"]))
    return {"curve": curve_dict(result), "theta": result.mean.tolist()}


# -- evaluation --------------------------------------------------------------------------------
def evaluate_policy(
    task: Balance4Push, policy: Policy, n: int, seed: int, backend: str = "symbolic",
    keep: int = 0, stride: int = 2,
) -> dict[str, Any]:
    """``n`` noisy roll-outs (roll-out ``i`` seeded ``[seed, i]``, the same on both backends).

    Returns costs, fallen flags and, for ``keep > 0``: the first ``keep`` joint-angle and
    control trajectories (every ``stride``-th step, NaN after a fall) and the joint-angle
    variance over all standing roll-outs per (strided) step.
    """
    rolls: list[Rollout] = [rollout(task, policy, np.random.default_rng([seed, i]), backend)
                            for i in range(n)]
    out: dict[str, Any] = {
        "costs": [float(r.cost) for r in rolls],
        "fallen": [bool(r.trajectory.terminated) for r in rolls],
    }
    if keep > 0:
        T = task.horizon
        q = np.full((n, T + 1, N_Q), np.nan)
        u = np.full((n, T, N_Q), np.nan)
        for i, r in enumerate(rolls):
            tr = r.trajectory
            q[i, : tr.n_steps + 1] = tr.states[:, :N_Q]
            u[i, : tr.n_steps] = tr.controls
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN steps after every fall
            var = np.nanvar(q[:, ::stride], axis=0)
        out["t"] = (np.arange(T + 1)[::stride] * task.dt).tolist()
        out["q"] = _nan_list(q[:keep, ::stride])
        out["u"] = _nan_list(u[:keep, ::stride])
        out["q_var"] = _nan_list(var)
    return out


def _nan_list(a: FloatArray) -> list[object]:
    """Nested lists with NaN as ``None`` (strict JSON)."""
    obj = np.round(a, 5).astype(object)
    obj[np.isnan(a)] = None
    return obj.tolist()


def cost_stats(costs: list[float]) -> tuple[float, float]:
    """Mean and standard deviation."""
    c = np.asarray(costs, dtype=float)
    return float(c.mean()), float(c.std())


def generalize(
    make_task: Callable[[float], Balance4Push], make_policy: Callable[[Balance4Push], Any],
    targets: list[float], stride: int = 2,
) -> dict[str, Any]:
    """Noise-free roll-out per final arm target: success (did not fall), cost, joint angles."""
    res: dict[str, Any] = {"targets": list(targets), "success": [], "cost": [], "q": [],
                           "t": []}
    for a in targets:
        task = make_task(a)
        r = rollout(task, make_policy(task), 0, noise=False)
        res["success"].append(not r.trajectory.terminated)
        res["cost"].append(float(r.cost))
        res["q"].append(np.round(r.trajectory.states[::stride, :N_Q], 5).tolist())
        res["t"].append((np.arange(r.trajectory.n_steps + 1)[::stride] * task.dt).tolist())
    return res


__all__ = ["DMP_DIM", "LWR_BANDWIDTH", "PmpCandidateCost", "add_to_model", "cost_stats",
           "curve_dict", "dmp_initial_mean", "dmp_space", "evaluate_policy", "generalize",
           "learn_dmp_cma", "learn_dmp_pi2", "learn_pmp", "pi2_basis", "seed_model"]
