r"""Shared parts of the ch. 10 balancing experiments (Sec. 10.5.1): templates, searches, runs.

The balancers act with the velocity-profile templates m1, m2 of the ch. 10 appendix; the 2-link
balancer (``balance2-push``, fall ranges of ch. 10.5.1, reward ``-C`` of ch. 10.5.1) has 21
parameters in the box :data:`BALANCE2_BOX`. A learning run draws ``popsize`` push forces per
iteration, asks the search for one parameter vector per force, runs the episodes as one batch on
the symbolic model and tells the costs; every ``eval_every`` episodes the policy's mean is
evaluated on fixed test forces (the recorded value is the mean reward ``-C`` over them).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import make_rng
from ocskills.core.types import FloatArray
from ocskills.experiments.ch10_vip.vip_config import VIP_SCHEMA, vip_settings
from ocskills.experiments.framework.schema import Choice, Count, Number, Schema
from ocskills.learn.policy_search import CMAES, VIP, BoxSpace
from ocskills.movement.templates import (
    M1_STARTS,
    M2_STARTS,
    VelocityTemplatePolicy,
    VelocityTemplates,
    velocity_template_box,
)
from ocskills.tasks import rollout
from ocskills.tasks.balance2 import PUSH_POINTS, Balance2Push, balance2_reward_cost
from ocskills.tasks.push_batch import run_push_batch
from ocskills.tasks.rigid import PushBalanceTask

#: Parameter box of the 2-link templates (our choice; the thesis gives none): set-points inside
#: the fall ranges of ch. 10.5.1 [rad], PD gains up to [Nm/rad], [Nm s/rad] per joint (ankle,
#: hip); slopes, rates and durations as :func:`velocity_template_box`'s defaults.
BALANCE2_BOX = {"set_point_lower": (-0.35, -0.05), "set_point_upper": (0.75, 1.55),
                "kp_upper": (1000.0, 2000.0), "kd_upper": (200.0, 400.0)}


#: Draws ``n`` push contexts (n, context_dim) [N s].
ForceSampler = Callable[[np.random.Generator, int], FloatArray]

#: The templates' start readings ``(m1_start, m2_start)`` (:class:`VelocityTemplatePolicy`).
Starts = tuple[str, str]

#: Budget keys shared by the balancing experiments.
SEARCH_SCHEMA: Schema = {
    **{k: v for k, v in VIP_SCHEMA.items() if k != "popsize"},
    "popsize": Count(2, 10_000),
    "m1_start": Choice(M1_STARTS),
    "torque_weight": Number(0.0, 1e3),
    "m2_start": Choice(M2_STARTS),
}

#: Algorithm 3's settings of Sec. 10.5.1: n_act = 5, P_z = 300, L = 10, 10 descent steps.
VIP_BUDGET = {"n_iterations": 10, "n_gradient_steps": 10, "n_act": 5.0, "penalty": 300.0,
              "penalty_reference": "none", "target_weights": "v", "start_from_target": True,
              "rho_scale": 1.0, "initial_std": 1.0, "m1_start": "measured",
              "m2_start": "measured", "torque_weight": 0.01}


def balance2_task(push_point: str = "hip") -> Balance2Push:
    """The 2-link push-balancing task of ch. 10.5.1 (its fall ranges and reward).

    ``push_point``: where the impulse acts, a key of :data:`PUSH_POINTS` (the budget key of the
    same name).
    """
    if push_point not in PUSH_POINTS:
        raise ConfigError(f"push_point must be one of {', '.join(PUSH_POINTS)}, got "
                          f"{push_point!r}")
    return Balance2Push(ranges="ch10.5.1", cost="ch10.5.1", push_frame=PUSH_POINTS[push_point])


def balance2_templates() -> VelocityTemplates:
    """m1 + m2 for the 2-link balancer (12 + 9 parameters) in :data:`BALANCE2_BOX`."""
    box = BALANCE2_BOX
    lower, upper = velocity_template_box(box["set_point_lower"], box["set_point_upper"],
                                         box["kp_upper"], box["kd_upper"])
    return VelocityTemplates(np.zeros(2), lower, upper)


def template_space(templates: VelocityTemplates) -> BoxSpace:
    """The templates' parameter box as a search space."""
    return BoxSpace(templates.lower, templates.upper, names=list(templates.parameter_names))


def make_vip(
    space: BoxSpace, context_space: BoxSpace, config: Mapping[str, Any], projection: str,
    learn_sigma2: bool, seed: int,
) -> VIP:
    """VIP (Algorithm 3) on the template parameters from the budget."""
    return VIP(space, context_space.dim, context_space=context_space,
               settings=vip_settings(config, projection, learn_sigma2),
               popsize=int(config["popsize"]), n_history=int(config["n_history"]), seed=seed)


def template_starts(config: Mapping[str, Any]) -> Starts:
    """The budget's ``(m1_start, m2_start)``."""
    return str(config["m1_start"]), str(config["m2_start"])


def template_policy(
    task: PushBalanceTask, templates: VelocityTemplates, params: ArrayLike, starts: Starts
) -> VelocityTemplatePolicy:
    """The PD tracking policy of ``params`` (k,) or (n, k) on ``task``'s control grid."""
    return VelocityTemplatePolicy(templates, params, task.dt, task.horizon_steps, starts[1],
                                  m1_start=starts[0])


def rewards(
    task: PushBalanceTask, templates: VelocityTemplates, params: FloatArray, forces: FloatArray,
    starts: Starts, torque_weight: float = 0.01,
) -> FloatArray:
    """Reward ``-C`` (n,) of each row of ``params`` (n, k) pushed by ``forces`` (n, n_s).

    ``torque_weight``: the factor of ``sum a^T a`` (budget key; 0.01 as written).
    """
    policy = template_policy(task, templates, params, starts)
    return -run_push_batch(task, policy, forces, torque_weight).costs


def learn_vip(
    search: VIP, task: PushBalanceTask, templates: VelocityTemplates, config: Mapping[str, Any],
    draw: ForceSampler, tests: FloatArray, seed: int,
) -> dict[str, Any]:
    """One VIP learning run (module docstring); ``time_s``, ``cpu_s``: its wall and CPU time [s].

    Records per evaluation the mean test reward (``reward``) and the fraction of test pushes
    the mean policy keeps balance for the whole episode (``success``).
    """
    rng = make_rng(seed + 1)
    starts, w_u = template_starts(config), float(config["torque_weight"])
    start, cpu_start = time.perf_counter(), time.process_time()
    episodes: list[int] = []
    curve: list[float] = []
    success: list[float] = []

    def evaluate(used: int) -> None:
        out = run_push_batch(task, template_policy(task, templates, search.mean(tests), starts),
                             tests, w_u)
        episodes.append(used)
        curve.append(-float(np.mean(out.costs)))
        success.append(float(np.mean(~out.fallen)))

    evaluate(0)
    for k in range(int(config["n_episodes"]) // search.popsize):
        s = draw(rng, search.popsize)
        w = search.ask(s)
        search.tell(s, w, -rewards(task, templates, w, s, starts, w_u))
        used = (k + 1) * search.popsize
        if used % int(config["eval_every"]) == 0:
            evaluate(used)
    return {"episodes": episodes, "reward": curve, "success": success,
            "final_params": search.mean(tests).tolist(), "time_s": time.perf_counter() - start,
            "cpu_s": time.process_time() - cpu_start}


def learn_cmaes(
    task: PushBalanceTask, templates: VelocityTemplates, config: Mapping[str, Any],
    draw: ForceSampler, tests: FloatArray, seed: int,
) -> dict[str, Any]:
    """CMA-ES, unaware of the push (each candidate runs at one drawn force).

    ``reward``: the mean's test reward; ``best``: the largest reward of any episode so far (the
    thesis' plot of CMA-ES, Fig. 10.4).
    """
    space = template_space(templates)
    es = CMAES(space, exploration_rate=float(config["cmaes_sigma"]),
               popsize=int(config["popsize"]), seed=seed)
    rng = make_rng(seed + 1)
    starts, w_u = template_starts(config), float(config["torque_weight"])

    def evaluate() -> float:
        mean = np.tile(es.mean, (tests.shape[0], 1))
        return float(np.mean(rewards(task, templates, mean, tests, starts, w_u)))

    episodes, curve, best = [0], [evaluate()], [-np.inf]
    top = -np.inf
    for k in range(int(config["n_episodes"]) // es.popsize):
        w = es.ask()
        r = rewards(task, templates, w, draw(rng, w.shape[0]), starts, w_u)
        es.tell(w, -r)
        top = max(top, float(r.max()))
        used = (k + 1) * es.popsize
        if used % int(config["eval_every"]) == 0:
            episodes.append(used)
            curve.append(evaluate())
            best.append(top)
    best[0] = best[1] if len(best) > 1 else curve[0]
    return {"episodes": episodes, "reward": curve, "best": best,
            "final_params": np.tile(es.mean, (tests.shape[0], 1)).tolist()}


def model_and_mujoco(
    task: PushBalanceTask, templates: VelocityTemplates, params: FloatArray,
    context: ArrayLike, starts: Starts, torque_weight: float = 0.01,
) -> dict[str, Any]:
    """Rewards ``-C`` of ch. 10.5.1 of one parameter vector on the model and in MuJoCo.

    Returns ``context`` (the push [N s] as a list), ``model_reward``, ``mujoco_reward`` and
    ``angles`` (the model's joint angles every 50 ms, (n, n_q) as lists).
    """
    ctx = np.atleast_1d(np.asarray(context, dtype=np.float64))
    out: dict[str, Any] = {"context": ctx.tolist()}
    for backend in ("symbolic", "mujoco"):
        policy = template_policy(task, templates, params, starts)
        run = rollout(task, policy, context=ctx, noise=False, backend=backend)
        key = "model" if backend == "symbolic" else "mujoco"
        out[f"{key}_reward"] = -balance2_reward_cost(run.trajectory, task.duration,
                                                     torque_weight)
        if backend == "symbolic":
            out["angles"] = run.trajectory.states[::5, :task.n_q].tolist()
    return out


def reward_gap(check: Mapping[str, Any]) -> float:
    """``|R_mujoco - R_model| / max(1, |R_model|)`` of a :func:`model_and_mujoco` result."""
    model = float(check["model_reward"])
    return abs(float(check["mujoco_reward"]) - model) / max(1.0, abs(model))


def aggregate_medians(
    records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]
) -> dict[str, Any]:
    """Medians over the trials (the thesis' statistic); the largest ``mujoco_reward_gap``."""
    out = {k: float(np.median([r["metrics"][k] for r in records]))
           for k in records[0]["metrics"] if k != "mujoco_reward_gap"}
    out["mujoco_reward_gap"] = float(max(r["metrics"]["mujoco_reward_gap"] for r in records))
    return out
