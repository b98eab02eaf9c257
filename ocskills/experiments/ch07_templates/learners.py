r"""The learners of the ch. 7 comparisons and one learning run of each.

``mt_tree`` / ``mt_gauss``: :class:`~ocskills.learn.value.SmdpLawer` on a
:class:`~ocskills.experiments.ch07_templates.problems.TemplateProblem` (the Table 7.1 templates
by default) with tree-based or Gaussian state kernels (``D`` for the templates on ``s`` and
``D_ext`` for the extended states ``[s, u_t]`` of m2, m4, Sec. 7.5.1.1), the parameter kernel
``D_W = param_scale / width^2`` per parameter (our choice: the thesis gives none), run by
:func:`~ocskills.learn.value.learn_templates`. ``flat``: ch. 4's
:class:`~ocskills.learn.value.Lawer` (``tau``, ``D``, ``D_A``) with ``gamma = exp(-beta dt)``.
Every cycle collects ``episodes`` exploring episodes and one greedy episode from the start state
of every task, fits, and records the greedy return (the mean over the tasks) over the first
``horizon`` seconds. Templates start within ``horizon`` seconds; with ``final_template = "full"``
the balancer, once chosen, runs its whole ``balance_hold`` and ends the episode (Sec. 7.5.1.1:
"m5 is always the final template and runs for 20 s"), with ``"cut"`` it is cut at ``horizon``
like the others (so that its value depends on the time left, which the state does not hold).
A run also returns the final greedy torques, their template decomposition, the greedy episodes
on every task and the same greedy policy's return on the MuJoCo twin.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.experiments.ch07_templates.problems import TemplateProblem, swingup1_problem
from ocskills.learn.value import (
    Lawer,
    SmdpLawer,
    TemplateLawer,
    TemplateLawerSettings,
    WrappedAngles,
    collect_transitions,
    episode_transitions,
    learn_templates,
    smdp_gamma,
)
from ocskills.movement.templates import Segment, TemplateEpisode, TemplateSet, run_episode
from ocskills.tasks.base import EpisodicTask

#: Method names of the ch. 7 comparisons (the metric suffixes).
METHODS = ("mt_tree", "mt_gauss", "flat")
#: Readings of "m5 ... runs for 20 s. Subsequently the episode is ended" (budget key
#: ``final_template``): the final template runs in full, or is cut at ``horizon``.
FINAL_TEMPLATE = ("full", "cut")


def horizon_steps(task: EpisodicTask, config: Mapping[str, Any]) -> int:
    """Control steps of an episode, ``round(horizon / dt)``."""
    return max(1, round(float(config["horizon"]) / task.dt))


def mt_learner(
    config: Mapping[str, Any], kernel: str, seed: int, lam: float | None = None,
    n_min: int | None = None, problem: TemplateProblem | None = None, dt: float = 0.05,
) -> SmdpLawer:
    """:class:`SmdpLawer` on ``problem`` (default: the 1-link swing-up) for the control step ``dt``.

    ``lam`` / ``n_min`` override the budget's values.
    """
    prob = swingup1_problem(config) if problem is None else problem
    templates = prob.templates
    models = []
    for p, m in enumerate(templates.templates):
        width = m.upper - m.lower
        settings = TemplateLawerSettings(
            kernel=kernel,
            state_metric=tuple(float(d) for d in config["D_ext" if m.extends_state else "D"]),
            param_metric=tuple(float(config["param_scale"]) / width**2),
            lam=float(config["lam"] if lam is None else lam),
            eta_exp=float(config["eta_exp"]),
            n_opt=int(config["n_opt"]), m_opt=int(config["m_opt"]),
            n_trees=int(config["n_trees"]), k_split=int(config["k_split"]),
            n_min=int(config["n_min"] if n_min is None else n_min),
            tree_backend=str(config["tree_backend"]),
            value_targets=str(config["value_targets"]), step_rule=str(config["step_rule"]),
            advantage_q=str(config["advantage_q"]), unsupported=str(config["unsupported"]),
            start=str(config["activation_start"]),
            seed=seed * 10 + p,
        )
        mean, std = prob.initial[p]
        models.append(TemplateLawer(m.lower, m.upper, settings, mean, std))
    return SmdpLawer(templates, models, n_s=prob.n_s, beta=float(config["beta"]), dt=dt,
                     iterations=int(config["iterations"]),
                     temperature=float(config["temperature"]), seed=seed)


def decomposition(
    episode_segments: Sequence[Segment], dt: float, templates: TemplateSet
) -> list[dict[str, Any]]:
    """Start time [s], duration [s], template name and parameters of every executed template."""
    names = templates.names
    out, t = [], 0.0
    for seg in episode_segments:
        out.append({"template": names[seg.template], "start_s": t,
                    "duration_s": seg.n_steps * dt, "parameters": seg.parameters.tolist()})
        t += seg.n_steps * dt
    return out


def episode_summary(episode: TemplateEpisode, templates: TemplateSet, dt: float,
                    steps: int | None = None) -> dict[str, Any]:
    """Return, torques (T, n_u), states (T + 1, n_x), template decomposition of an episode.

    The return sums the first ``steps`` step costs (all by default); ``terminal``: the task's
    state became terminal (fallen, for the balancing task).
    """
    return {"return": -float(np.sum(episode.step_costs[:steps])),
            "terminal": bool(episode.segments[-1].terminated),
            "torques": episode.controls.tolist(), "states": episode.states.tolist(),
            "templates": decomposition(episode.segments, dt, templates)}


def mt_run(
    task: EpisodicTask | Sequence[EpisodicTask], config: Mapping[str, Any], kernel: str,
    seed: int, lam: float | None = None, n_min: int | None = None, mujoco: bool = False,
    problem: TemplateProblem | None = None,
) -> dict[str, Any]:
    """One MT learning run: greedy returns per cycle, final torques and decomposition.

    With several tasks, ``final`` holds the final greedy episode of every task and
    ``mujoco_returns`` their returns on the MuJoCo twin (``mujoco_return`` their mean).
    """
    tasks = [task] if isinstance(task, EpisodicTask) else list(task)
    prob = swingup1_problem(config) if problem is None else problem
    learner = mt_learner(config, kernel, seed, lam, n_min, prob, tasks[0].dt)
    n = horizon_steps(tasks[0], config)
    t0 = time.perf_counter()
    full = str(config["final_template"]) == "full"
    records = learn_templates(learner, tasks if len(tasks) > 1 else tasks[0],
                              int(config["cycles"]), int(config["episodes"]), prob.observe, n,
                              float(config["beta"]), seed, finish_final=full, return_steps=n)
    final = records[-1].greedy_episode
    dt = tasks[0].dt
    out: dict[str, Any] = {
        "returns": [r.greedy_return for r in records],
        "episodes": [r.n_episodes for r in records],
        "torques": final.controls[:, 0].tolist() if final.controls.shape[1] == 1
        else final.controls.tolist(),
        "templates": decomposition(final.segments, dt, prob.templates),
        "wall_time_s": time.perf_counter() - t0,
    }
    if len(tasks) > 1:
        out["final"] = [episode_summary(e, prob.templates, dt, n)
                        for e in records[-1].task_episodes]
    if mujoco:
        returns = [-float(np.sum(run_episode(
            t, prob.templates, learner.decider(prob.observe, False), seed, max_steps=n,
            backend="mujoco", finish_final=full).step_costs[:n])) for t in tasks]
        out["mujoco_return"] = float(np.mean(returns))
        if len(tasks) > 1:
            out["mujoco_returns"] = returns
    return out


def flat_run(
    task: EpisodicTask, config: Mapping[str, Any], seed: int, mujoco: bool = False
) -> dict[str, Any]:
    """One flat LAWER run with the same collection scheme (``episodes`` + 1 greedy).

    The observation wraps the task's joint angles (the swing-ups).
    """
    lo, hi = task.control_bounds
    gamma = smdp_gamma(float(config["beta"]), task.dt)
    learner = Lawer(task.n_x, lo, hi, D=list(config["D"]), D_A=list(config["D_A"]),
                    tau=float(config["tau"]), iterations=int(config["flat_iterations"]),
                    gamma=gamma, seed=seed)
    obs, n = WrappedAngles(task.n_x // 2), horizon_steps(task, config)
    rng = np.random.default_rng(seed)
    returns, episodes = [], []
    t0 = time.perf_counter()
    for c in range(int(config["cycles"])):
        learner.add(collect_transitions(task, learner.behavior_policy(obs),
                                        int(config["episodes"]), 0, rng, obs, n))
        learner.add(episode_transitions(task, learner.greedy_policy(obs), rng, obs, n)[0])
        learner.fit()
        returns.append(learner.evaluate(task, obs, n)[0])
        episodes.append((c + 1) * (int(config["episodes"]) + 1))
    controls = learner.evaluate(task, obs, n)[1]
    out: dict[str, Any] = {
        "returns": returns, "episodes": episodes,
        "torques": controls[:, 0].tolist() if controls.shape[1] == 1 else controls.tolist(),
        "templates": [], "wall_time_s": time.perf_counter() - t0,
    }
    if mujoco:
        out["mujoco_return"] = learner.evaluate(task, obs, n, backend="mujoco")[0]
    return out


def method_run(
    method: str, task: EpisodicTask, config: Mapping[str, Any], seed: int, mujoco: bool,
    problem: TemplateProblem | None = None,
) -> dict[str, Any]:
    """:func:`mt_run` (``mt_tree``, ``mt_gauss``) or :func:`flat_run` (``flat``)."""
    if method == "flat":
        return flat_run(task, config, seed, mujoco)
    return mt_run(task, config, "tree" if method == "mt_tree" else "gauss", seed, mujoco=mujoco,
                  problem=problem)
