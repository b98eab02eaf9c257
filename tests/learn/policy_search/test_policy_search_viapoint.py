"""CMA-ES and PI2 on the thesis' via-point task (ch. 8.3.1) through ``tasks.rollout``.

CMA-ES: the policy is open loop, ``theta`` holds 5 piecewise-constant accelerations (10 steps
each). Without noise the extrinsic cost is exactly quadratic in ``theta``, so its minimum ``C*``
follows from a quadratic fit of 1 + 2*5 + 10 roll-outs (exact up to rounding) and a linear solve.

PI2: the controls are linear in the parameters through normalized Gaussian activations,
``u_t = g_t^T (theta + eps_t)`` (eq. (9.3)); the task's step costs and final cost give ``S``.
"""

from __future__ import annotations

import numpy as np

from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    AveragedEvaluator,
    BoxSpace,
    RolloutEvaluator,
    StepOutcome,
    optimize,
    task_episode_cost,
)
from ocskills.tasks import make_task, rollout

N_SEG = 5


def test_cma_on_viapoint_reaches_the_quadratic_optimum() -> None:
    task = make_task("viapoint-1d")
    steps = task.horizon // N_SEG

    def controls(theta: np.ndarray) -> np.ndarray:
        return np.repeat(theta, steps)[:, None]

    cost = task_episode_cost(task, controls, noise=False)
    f = lambda th: cost(np.asarray(th, dtype=float), np.random.default_rng(0))  # noqa: E731
    # exact quadratic model f = 0.5 th^T H th + g^T th + c by central differences
    s, eye = 10.0, np.eye(N_SEG) * 10.0
    c0 = f(np.zeros(N_SEG))
    fp = np.array([f(e) for e in eye])
    fm = np.array([f(-e) for e in eye])
    g = (fp - fm) / (2 * s)
    H = np.diag((fp + fm - 2 * c0) / s**2)
    for i in range(N_SEG):
        for j in range(i + 1, N_SEG):
            H[i, j] = H[j, i] = (f(eye[i] + eye[j]) - fp[i] - fp[j] + c0) / s**2
    theta_opt = -np.linalg.solve(H, g)
    c_opt = f(theta_opt)
    assert c_opt < 0.01 * c0  # the optimum removes > 99 % of the cost of theta = 0

    space = BoxSpace.uniform(N_SEG, -200.0, 200.0, prefix="u")  # optimum inside (|u| < 100)
    ev = AveragedEvaluator(cost, space=space, seed=0)
    res = optimize(CMAES(space, exploration_rate=0.1, seed=0), ev, n_episodes=400)
    # within 0.5 % of the available improvement (measured ~0.04 %), and never below C*
    assert (res.best_cost - c_opt) / (c0 - c_opt) < 5e-3
    assert res.best_cost >= c_opt * (1 - 1e-9)


def test_pi2_on_viapoint_reduces_cost_by_90_percent() -> None:
    task = make_task("viapoint-1d")
    n_t, n_b = task.horizon, 8
    t = np.arange(n_t) / n_t
    g = np.exp(-0.5 * ((t[:, None] - np.linspace(0, 1, n_b)[None, :]) / 0.07) ** 2)
    g /= g.sum(axis=1, keepdims=True)

    def step_rollout(step_params: np.ndarray, rng: np.random.Generator) -> StepOutcome:
        r = rollout(task, np.sum(g * step_params, axis=1)[:, None], rng, noise=False)
        traj = r.trajectory
        return StepOutcome(traj.step_costs, task.final_cost(traj.states[-1]), g)

    def noise_free(params: np.ndarray) -> np.ndarray:
        return np.array([rollout(task, (g @ p)[:, None], 0, noise=False).cost for p in params])

    space = BoxSpace.uniform(n_b, -300.0, 300.0, prefix="w")
    pi2 = PI2(space, n_t, mean=np.zeros(n_b), exploration_rate=0.1, popsize=10, n_reuse=5,
              decay=0.95, noise="episode", seed=0)
    c0 = noise_free(pi2.mean[None, :])[0]
    res = optimize(pi2, RolloutEvaluator(step_rollout, seed=1), n_iterations=40,
                   mean_evaluate=noise_free)
    # > 90 % reduction of the cost of the mean in 400 roll-outs (measured 96-97 % over seeds)
    assert res.curve.mean_cost[-1] < 0.1 * c0
