r"""The ch. 4 learners by method name, one greedy learning curve per method, and its statistics.

Methods: ``lawer`` (:class:`~ocskills.learn.value.Lawer`), ``cetree``, ``cenet``, ``celwr`` (the
CE baselines of ch. 4.5). A run learns ``cycles`` data-collection / FQI cycles and records
the exploration-free return from the fixed start after each, the final greedy actions, the
wall time and the final greedy return on the MuJoCo twin (rigid-body tasks).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.experiments.framework.schema import Choice, Count, ListOf, Number, Schema
from ocskills.learn.value import FittedQIteration, Lawer, ce_lwr, ce_net, ce_tree
from ocskills.learn.value.collect import Observation
from ocskills.tasks.base import EpisodicTask

#: Method names of the ch. 4 experiments.
METHODS = ("lawer", "cetree", "cenet", "celwr")


def make_learner(
    method: str, task: EpisodicTask, config: Mapping[str, Any], seed: int, tau: float
) -> FittedQIteration:
    """The learner ``method`` with the task's ``D``, ``D_A`` and the thesis' settings."""
    lo, hi = task.control_bounds
    n_s, it, gamma = task.n_x, int(config["iterations"]), float(config.get("gamma", 0.99))
    d, d_a = list(config["D"]), list(config["D_A"])
    if method == "lawer":
        return Lawer(n_s, lo, hi, D=d, D_A=d_a, tau=tau, iterations=it, gamma=gamma, seed=seed)
    if method == "cetree":
        return ce_tree(n_s, lo, hi, seed=seed, iterations=it, gamma=gamma)
    if method == "cenet":
        return ce_net(n_s, lo, hi, seed=seed, iterations=it, gamma=gamma)
    if method == "celwr":
        return ce_lwr(n_s, lo, hi, metric=d + d_a, seed=seed, iterations=it, gamma=gamma)
    raise UnknownNameError("method", method, METHODS)


def check_methods(methods: object) -> list[str]:
    """Validate a list of method names."""
    if not isinstance(methods, list | tuple) or not methods:
        raise ConfigError(f"methods must be a non-empty list of {', '.join(METHODS)}")
    for m in methods:
        if m not in METHODS:
            raise UnknownNameError("method", str(m), METHODS)
    return [str(m) for m in methods]


def check_config(config: Mapping[str, Any]) -> None:
    """Each method at most once (the values themselves are checked by the budget schema)."""
    methods = check_methods(config["methods"])
    if len(set(methods)) != len(methods):
        raise ConfigError(f"methods must not repeat, got {methods}")


def learner_schema(n_s: int, n_a: int) -> Schema:
    """Budget schema of the learner keys for ``n_s`` state and ``n_a`` action variables."""
    return {
        "tau": Number(positive=True, maximum=1e3),
        "D": ListOf(Number(positive=True), min_len=n_s, max_len=n_s),  # state kernel
        "D_A": ListOf(Number(positive=True), min_len=n_a, max_len=n_a),  # action kernel
        "methods": ListOf(Choice(METHODS), min_len=1, max_len=len(METHODS)),
        "cycles": Count(1, 10_000),
        "iterations": Count(1, 10_000),
        "n_fixed": Count(1, 1000),
        "n_random": Count(0, 1000),
        "n_steps": Count(1, 100_000),
    }


def learning_run(
    method: str,
    task: EpisodicTask,
    config: Mapping[str, Any],
    seed: int,
    observe: Observation,
    tau: float,
    mujoco: bool = False,
) -> dict[str, Any]:
    """One learning run: curve, final greedy actions, wall time (and the MuJoCo return)."""
    learner = make_learner(method, task, config, seed, tau)
    t0 = time.perf_counter()
    n_steps = config.get("n_steps")
    curve = learner.learn(
        task, int(config["cycles"]), int(config["n_fixed"]), int(config["n_random"]), observe,
        None if n_steps is None else int(n_steps),
    )
    wall = time.perf_counter() - t0
    final = curve[-1]
    out: dict[str, Any] = {
        "returns": [r.greedy_return for r in curve],
        "actions": final.greedy_actions.tolist(),
        "wall_time_s": wall,
        "n_samples": final.n_samples,
    }
    if mujoco:
        out["mujoco_return"] = learner.evaluate(
            task, observe, None if n_steps is None else int(n_steps), backend="mujoco"
        )[0]
    return out


def run_methods(
    task: EpisodicTask,
    config: Mapping[str, Any],
    seed: int,
    observe: Observation,
    mujoco: bool = False,
) -> dict[str, dict[str, Any]]:
    """:func:`learning_run` of every method of ``config["methods"]`` with ``config["tau"]``."""
    tau = float(config["tau"])
    return {
        m: learning_run(m, task, config, seed, observe, tau, mujoco=mujoco)
        for m in check_methods(config["methods"])
    }


def jerk(actions: ArrayLike) -> float:
    """Mean squared change of the action per step, ``mean |a_{t+1} - a_t|^2``."""
    a = np.asarray(actions, dtype=np.float64)
    if a.shape[0] < 2:
        return 0.0
    return float(np.mean(np.sum(np.diff(a, axis=0) ** 2, axis=1)))


def confidence_interval(values: Sequence[float]) -> float:
    """Half width of the 95 % confidence interval of the mean (Student t; 0 for one value)."""
    v = np.asarray(values, dtype=np.float64)
    if v.size < 2:
        return 0.0
    return float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))


def method_metrics(runs: Sequence[Mapping[str, Any]], method: str) -> dict[str, float]:
    """``final_return``, ``early_return``, ``jerk`` and ``wall_time`` of one method over trials."""
    curves = np.array([r["returns"] for r in runs], dtype=np.float64)
    n_early = max(1, curves.shape[1] // 5)
    finals = curves[:, -1]
    out = {
        f"final_return_{method}_mean": float(finals.mean()),
        f"final_return_{method}_std": float(finals.std()),
        f"early_return_{method}_mean": float(curves[:, :n_early].mean()),
        f"jerk_{method}": float(np.mean([jerk(r["actions"]) for r in runs])),
        f"wall_time_{method}_s": float(np.mean([r["wall_time_s"] for r in runs])),
    }
    if all("mujoco_return" in r for r in runs):
        gaps = [abs(r["mujoco_return"] - r["returns"][-1]) for r in runs]
        out[f"mujoco_gap_{method}"] = float(np.max(gaps))
    return out


def all_method_metrics(records: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """:func:`method_metrics` of every method in the trial records (``record["runs"]``)."""
    metrics: dict[str, float] = {}
    for m in records[0]["runs"]:
        metrics.update(method_metrics([r["runs"][m] for r in records], m))
    return metrics
