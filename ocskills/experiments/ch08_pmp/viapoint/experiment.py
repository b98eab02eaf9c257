"""``ch8-viapoint``: PMPs vs DMPs on the one-dimensional via-point task (ch. 8.3.1).

One trial (one seed of every learner):

1. the optimal PMP - the LQG optimum of the task, AICO on the four-phase via-point cost that
   equals ``C(tau)`` (:func:`~ocskills.movement.pmp.viapoint.viapoint_lqg_cost`) - and the
   hand-set ``N = 2`` PMP read off the cost (:func:`.pmp_viapoint.viapoint_handset_theta`);
2. the best DMP: imitation of the optimal PMP's mean with CMA-optimized gains ``k_pos, k_vel``
   under noise (the PD law has no feed-forward term, so the weights are fitted to the mean
   shifted by the tracking lag, re-fitted for every pair of gains); since that DMP is poor
   (see below), the best available DMP is the lowest *exact* expected cost among: CMA over
   all 12 parameters near it or near the DMP learned without noise, and the global optimum in
   the Table 8.3 box (:func:`~ocskills.experiments.ch08_pmp.viapoint.best_dmp.best_dmp_global`, also
   the metric ``best_dmp_cost_global``; ``best_dmp_cost_floor`` is the lower bound of every DMP
   with constant gains); 1000 noisy roll-outs of the optimal PMP and of the best DMP (Fig. 8.3);
3. learning curves (Fig. 8.4): PMP-CMA, DMP-CMA, DMP-PI2 without noise and with sigma = 20
   (CMA evaluations averaged over 20 roll-outs); the curve is the *exact* expected cost of the
   search mean (moment propagation), against the episodes used for learning;
4. learned PMP parameters of the first via-point (Table 8.1, log10 factors as in the thesis);
5. generalization to the targets 1.5 .. 0.5 (Fig. 8.5): PMP re-planned with the new g^[N], DMP
   with the new goal, and the PMP with the via-point moved with the target.

The budget keys ``dmp_spacing`` and ``dmp_feedforward`` choose how the DMP is read
(:class:`~ocskills.experiments.ch08_pmp.viapoint.core.DmpReading`) for every DMP path. The budgets
use basis centers equally spaced in *time* (``dmp_spacing="time"``) and the appendix's PD law
without feed-forward (``dmp_feedforward=false``). The appendix says the centers are "typically
equally spaced in the range of s"; read literally (``--set dmp_spacing=phase``) 8 of the 10
centers fall into the first 0.2 s and the best DMP in the Table 8.3 box costs 3614, far from the
thesis' 1286. Time spacing matches the thesis' own remark that the *last few* centers need very
large weights because ``s`` "almost vanishes in the end of the movement" (with phase spacing only
one center lies in the last 0.28 s and no optimal weight is large), and its best DMP costs 1337.

The PMPs' via-point cost (eq. (8.3)) charges the state cost at the via-points only
(``pmp_running_state_cost=false``; ``true`` is the text's running cost at every step of a phase,
:mod:`ocskills.movement.pmp.viapoint_cost`). Ch. 8.3.1 says the PMP read off the extrinsic cost is
the
LQG optimum; with the running cost it costs 19 931 against the optimum's 1206, with via-point
costs only it is the optimum (tested), and the learned PMP can then approach it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.types import FloatArray
from ocskills.experiments.ch08_pmp.viapoint import core
from ocskills.experiments.ch08_pmp.viapoint.best_dmp import best_dmp_global
from ocskills.experiments.ch08_pmp.viapoint.figures import make_figures
from ocskills.experiments.framework.budget import config_flag
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean as _mean
from ocskills.experiments.framework.results import trial_std as _std
from ocskills.experiments.framework.schema import (
    Choice,
    Count,
    Flag,
    Record,
    Schema,
    check_at_most,
)
from ocskills.learn.policy_search import SearchResult
from ocskills.movement import pmp_aico_options, shift_via_points, viapoint_handset_theta
from ocskills.movement.dmp.primitive import BASIS_SPACINGS

TARGETS = (1.5, 1.25, 1.0, 0.75, 0.5)
#: A learner "reached" the DMP's level when its curve came within 5 % of the final cost of the
#: DMP learned by CMA (the DMP's own count is then when it got within 5 % of its final value).
THRESHOLD_FACTOR = 1.05


def _learned(res: SearchResult, noisy: bool) -> tuple[np.ndarray, float, dict[str, list[float]]]:
    """Learned parameters, their exact cost and the learning curve.

    Without noise every candidate's cost is exact: the learned policy is the best candidate and
    the curve its cost so far (the CMA mean can sit far off a curved valley of the DMP costs).
    With noise the candidates' averages are biased low: the learned policy is the search mean
    and the curve the exact expected cost of the mean after each iteration.
    """
    c = res.curve
    values = c.mean_cost if noisy else c.best_so_far
    theta = res.mean if noisy else res.best_params
    curve = {"episodes": [int(e) for e in c.episodes], "cost": values.tolist()}
    return theta, float(values[-1]), curve


def _episodes_to(curve: Mapping[str, Sequence[float]], threshold: float) -> float | None:
    best = np.minimum.accumulate(np.asarray(curve["cost"], dtype=float))
    hit = np.flatnonzero(best <= threshold)
    return None if hit.size == 0 else float(curve["episodes"][hit[0]])


def _rollouts(setup: core.ViaPointSetup, K: FloatArray, k: FloatArray, n: int, seed: int,
              keep: int) -> dict[str, Any]:
    costs, phi = core.evaluate_law(setup, K, k, n, np.random.default_rng(seed))
    return {"cost_mean": float(costs.mean()), "cost_std": float(costs.std()),
            "expected": core.expected_cost(setup, K, k, True),
            "noise_free": core.expected_cost(setup, K, k, False),
            "phi_std": phi.std(axis=0).tolist(), "phi": phi[:keep].tolist(),
            "phi_mean": phi.mean(axis=0).tolist()}


def _table_row(theta: ArrayLike) -> dict[str, float]:
    th = np.asarray(theta, dtype=float)
    ln10 = np.log(10.0)
    return {"d1": float(th[0]), "g1": float(th[1]), "log10_r1_pos": float(th[2] / ln10),
            "log10_r1_vel": float(th[3] / ln10), "log10_h1": float(th[4] / ln10)}


#: Memory of one stored roll-out of the via-point task (its path and cost) [bytes].
_ROLLOUT_BYTES = 4096
#: Fewest episodes a CMA-ES run of the trial needs: two generations of its population.
_MIN_EPISODES = 20

SCHEMA: Schema = {
    "n_eval": Count(1, item_bytes=_ROLLOUT_BYTES),
    "n_plot": Count(1, item_bytes=_ROLLOUT_BYTES),
    "n_average": Count(1, item_bytes=_ROLLOUT_BYTES),
    "gain_episodes": Count(_MIN_EPISODES, item_bytes=_ROLLOUT_BYTES),
    "refine_evaluations": Count(_MIN_EPISODES, item_bytes=_ROLLOUT_BYTES),
    **{key: Record({"pmp": Count(_MIN_EPISODES, item_bytes=_ROLLOUT_BYTES),
                    "dmp": Count(_MIN_EPISODES, item_bytes=_ROLLOUT_BYTES),
                    "pi2_iterations": Count(1, item_bytes=10 * _ROLLOUT_BYTES)})
       for key in ("episodes_nonoise", "episodes_noise")},
    "dmp_spacing": Choice(BASIS_SPACINGS),
    "dmp_feedforward": Flag(),
    "pmp_running_state_cost": Flag(),
}


def check_config(config: Mapping[str, Any]) -> None:
    """Refuse, before any work, a DMP or PMP reading the trials cannot run.

    The values themselves are checked by :data:`SCHEMA`; here what ties them together.
    """
    core.DmpReading.from_budget(config)
    config_flag(config, "pmp_running_state_cost", True)
    check_at_most(config, "n_plot", "n_eval")  # the plotted roll-outs are the first n_plot


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """All learners of one seed (see the module docstring)."""
    running = config_flag(config, "pmp_running_state_cost", True)
    setup = core.make_setup(dmp=core.DmpReading.from_budget(config), running_state_cost=running)
    n_eval, keep, n_avg = int(config["n_eval"]), int(config["n_plot"]), int(config["n_average"])
    rec: dict[str, Any] = {"metrics": {}, "dt": setup.task.dt,
                           "via_index": setup.task.via_index, "dmp_reading": setup.dmp.as_dict(),
                           "pmp_running_state_cost": running}
    m = rec["metrics"]
    # 1. optimal and hand-set PMPs
    plan = setup.pmp.plan_cost(setup.cost)
    rec["optimal_pmp"] = _rollouts(setup, plan.K, plan.k, n_eval, seed, keep)
    handset = viapoint_handset_theta(setup.task)
    Kh, kh = core.pmp_law(setup, handset)
    rec["handset_pmp"] = _rollouts(setup, Kh, kh, n_eval, seed, 0)
    # 2. learning (4. Table 8.1 rows from the learned PMPs)
    learned: dict[str, np.ndarray] = {}
    for noisy in (False, True):
        tag = "noise" if noisy else "nonoise"
        eps = config["episodes_noise" if noisy else "episodes_nonoise"]
        runs = {
            "pmp_cma": core.learn_cma(setup, "pmp", noisy, int(eps["pmp"]), n_avg, seed),
            "dmp_cma": core.learn_cma(setup, "dmp", noisy, int(eps["dmp"]), n_avg, seed + 1),
            "dmp_pi2": core.learn_pi2(setup, noisy, int(eps["pi2_iterations"]), seed + 2),
        }
        rec[f"curves_{tag}"] = {}
        for name, r in runs.items():
            theta, final, curve = _learned(r, noisy)
            learned[f"{name}_{tag}"] = theta
            m[f"final_{name}_{tag}"] = final
            rec[f"curves_{tag}"][name] = curve
        rec[f"pmp_theta_{tag}"] = learned[f"pmp_cma_{tag}"].tolist()
        rec[f"table_8_1_{tag}"] = _table_row(learned[f"pmp_cma_{tag}"])
        thr = THRESHOLD_FACTOR * m[f"final_dmp_cma_{tag}"]
        for name in ("pmp_cma", "dmp_cma", "dmp_pi2"):
            m[f"episodes_to_threshold_{name}_{tag}"] = _episodes_to(
                rec[f"curves_{tag}"][name], thr)
    # 3. best DMP: imitation of the optimal mean with gains optimized under noise (20-roll-out
    # averages), then the lowest exact expected cost near it or near the DMP learned without
    # noise (refine_exact)
    mean = (plan.x[:, 0], plan.x[:, 1], plan.u[:, 0])
    w, gains, _ = core.optimize_gains(setup, None, int(config["gain_episodes"]), n_avg, seed,
                                      mean=mean)
    imitated = np.concatenate([w, gains])
    rec["imitated_dmp"] = _rollouts(setup, *core.dmp_law(setup, imitated), n_eval, seed, 0)
    candidates = {"imitation": (imitated, rec["imitated_dmp"]["expected"])}
    n_ref = int(config["refine_evaluations"])
    candidates["imitation+refined"] = core.refine_exact(setup, imitated, n_ref, seed + 7)
    candidates["learned-without-noise+refined"] = core.refine_exact(
        setup, learned["dmp_cma_nonoise"], n_ref, seed + 8)
    best_global = best_dmp_global(setup)
    candidates["global"] = (best_global.theta, best_global.cost)
    m["best_dmp_cost_global"] = best_global.cost
    m["best_dmp_cost_floor"] = rec["optimal_pmp"]["noise_free"] + best_global.noise_floor
    source = min(candidates, key=lambda key: candidates[key][1])
    best_theta = np.asarray(candidates[source][0])
    rec["best_dmp"] = _rollouts(setup, *core.dmp_law(setup, best_theta), n_eval, seed, keep)
    rec["best_dmp_theta"] = best_theta.tolist()
    rec["best_dmp_source"] = source
    rec["best_dmp_candidates"] = {key: float(v[1]) for key, v in candidates.items()}
    for name, law in (("pmp_cma", core.pmp_law), ("dmp_cma", core.dmp_law),
                      ("dmp_pi2", core.dmp_law)):
        K, k = law(setup, learned[f"{name}_noise"])
        rec[f"learned_{name}"] = _rollouts(setup, K, k, n_eval, seed + 3, 0)
    # 5. generalization (learned in the noisy setting)
    gen: dict[str, list[list[float]]] = {"pmp": [], "dmp": [], "pmp_adapted": []}
    theta_pmp, theta_dmp = learned["pmp_cma_noise"], learned["dmp_cma_noise"]
    zero = np.zeros((1, setup.task.horizon, 1))
    for target in TARGETS:
        s = core.make_setup(target=target, dmp=setup.dmp, running_state_cost=running)
        pmp = s.pmp
        X = pmp.plan(theta_pmp).x[:, 0]
        moved = shift_via_points(theta_pmp, [target - 1.0], 2, 1, 1)
        free = pmp.__class__(s.task.dynamics, s.x0, [target], horizon=s.task.horizon,
                             check_bounds=False, options=pmp_aico_options(compute_beliefs=False),
                             running_state_cost=running)
        Xa = free.plan(moved).x[:, 0]
        Kd, kd = core.dmp_law(s, theta_dmp)
        Xd = core.rollout_costs(s, Kd, kd, zero)[1][0]
        gen["pmp"].append(X.tolist())
        gen["pmp_adapted"].append(Xa.tolist())
        gen["dmp"].append(Xd.tolist())
    rec["generalisation"] = gen
    rec["learned_via_point_pmp"] = float(theta_pmp[1])
    rec["learned_via_time_pmp"] = float(theta_pmp[0])
    v = setup.task.via_index
    v_learned = int(np.rint(theta_pmp[0] / setup.task.dt))
    for key in ("pmp", "dmp"):
        m[f"viapoint_error_generalisation_{key}"] = float(np.mean(
            [abs(x[v] - setup.task.via_point) for x in gen[key]]))
    m["viapoint_error_generalisation_pmp_adapted"] = float(np.mean(
        [abs(x[v_learned] - (theta_pmp[1] + t - 1.0)) for x, t in zip(gen["pmp_adapted"], TARGETS,
                                                              strict=True)]))
    for key in ("optimal_pmp", "handset_pmp", "imitated_dmp", "best_dmp", "learned_pmp_cma",
                "learned_dmp_cma", "learned_dmp_pi2"):
        m[f"{key}_cost_mean"] = rec[key]["cost_mean"]
        m[f"{key}_cost_std"] = rec[key]["cost_std"]
        m[f"{key}_expected_cost"] = rec[key]["expected"]
    return rec


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Means (and stds) over trials; the thesis' metric names first."""
    out: dict[str, Any] = {
        "optimal_pmp_cost_mean": _mean(records, "optimal_pmp_cost_mean"),
        "optimal_pmp_cost_std": _mean(records, "optimal_pmp_cost_std"),
        "best_dmp_cost_mean": _mean(records, "best_dmp_cost_mean"),
        "best_dmp_cost_std": _mean(records, "best_dmp_cost_std"),
        "best_dmp_cost_global": _mean(records, "best_dmp_cost_global"),
        "best_dmp_cost_floor": _mean(records, "best_dmp_cost_floor"),
        "learned_pmp_cost_mean": _mean(records, "learned_pmp_cma_cost_mean"),
        "learned_pmp_cost_std": _mean(records, "learned_pmp_cma_cost_std"),
        "learned_dmp_cmaes_cost_mean": _mean(records, "learned_dmp_cma_cost_mean"),
        "learned_dmp_cmaes_cost_std": _mean(records, "learned_dmp_cma_cost_std"),
        "learned_dmp_pi2_cost_mean": _mean(records, "learned_dmp_pi2_cost_mean"),
        "episodes_to_threshold_pmp": _mean(records, "episodes_to_threshold_pmp_cma_noise"),
        "episodes_to_threshold_dmp": _mean(records, "episodes_to_threshold_dmp_cma_noise"),
        "viapoint_error_generalisation_pmp": _mean(records, "viapoint_error_generalisation_pmp"),
        "viapoint_error_generalisation_dmp": _mean(records, "viapoint_error_generalisation_dmp"),
    }
    keys = sorted({k for r in records for k in r["metrics"]})
    for k in keys:
        if k.startswith(("final_", "episodes_to_threshold_", "handset_", "imitated_",
                         "optimal_pmp_expected", "viapoint_error_generalisation_pmp_adapted")):
            out[f"{k}_mean" if k.startswith(("final_", "episodes")) else k] = _mean(records, k)
            if k.startswith("final_"):
                out[f"{k}_std"] = _std(records, k)
    for tag in ("nonoise", "noise"):
        for col in ("d1", "g1", "log10_r1_pos", "log10_r1_vel", "log10_h1"):
            vals = [r[f"table_8_1_{tag}"][col] for r in records]
            out[f"table_8_1_{tag}_{col}_mean"] = float(np.mean(vals))
            out[f"table_8_1_{tag}_{col}_std"] = float(np.std(vals))
    out["trials"] = float(len(records))
    return out


def _figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
             out_dir: Path) -> list[Path]:
    return make_figures(records, metrics, out_dir)


def _episodes(pmp: int, dmp: int, pi2: int) -> dict[str, int]:
    return {"pmp": pmp, "dmp": dmp, "pi2_iterations": pi2}


#: The DMP reading of every budget: time-spaced centers, no feed-forward (module docstring).
_READING = {**core.DMP_READING_KEYS, "dmp_spacing": "time", "pmp_running_state_cost": False}


register(
    Experiment(
        name="ch8-viapoint",
        description="PMP vs DMP on the 1-D via-point task: optimality, learning, generalization "
                    "(ch. 8.3.1)",
        budgets={
            "smoke": {"trials": 1, "n_eval": 50, "n_plot": 10, "n_average": 3,
                      "gain_episodes": 36, "refine_evaluations": 22,
                      "episodes_nonoise": _episodes(20, 22, 2),
                      "episodes_noise": _episodes(30, 33, 2), **_READING},
            "default": {"trials": 4, "n_eval": 1000, "n_plot": 100, "n_average": 20,
                        "gain_episodes": 2000, "refine_evaluations": 10000,
                        "episodes_nonoise": _episodes(3000, 10000, 500),
                        "episodes_noise": _episodes(40000, 100000, 500), **_READING},
            "paper": {"trials": 15, "n_eval": 1000, "n_plot": 100, "n_average": 20,
                      "gain_episodes": 4000, "refine_evaluations": 30000,
                      "episodes_nonoise": _episodes(3000, 20000, 2000),
                      "episodes_noise": _episodes(40000, 200000, 2000), **_READING},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=_figures,
        reference={
            "optimal_pmp_cost_mean": 1173.0,
            "optimal_pmp_cost_std": 596.0,
            "best_dmp_cost_mean": 1286.0,
            "best_dmp_cost_std": 556.0,
            "learned_pmp_cost_mean": 1190.0,
            "learned_pmp_cost_std": 584.0,
            "learned_dmp_cmaes_cost_mean": 1478.0,
            "learned_dmp_cmaes_cost_std": 837.0,
            "final_pmp_cma_noise_mean": 1034.0,
            "final_pmp_cma_noise_std": 1.46,
            "final_dmp_cma_noise_mean": 1876.0,
            "final_dmp_cma_noise_std": 131.0,
            "learned_dmp_pi2_cost_mean": "worse than CMA (Fig. 8.4)",
            "episodes_to_threshold_pmp": "an order of magnitude fewer than DMP (Fig. 8.4)",
            "viapoint_error_generalisation_pmp": "small (Fig. 8.5b)",
            "viapoint_error_generalisation_dmp": "large: misses the via-point (Fig. 8.5a)",
            "table_8_1_noise_d1_mean": 0.29,
            "table_8_1_noise_g1_mean": -0.23,
            "table_8_1_noise_log10_r1_pos_mean": 4.93,
            "table_8_1_noise_log10_r1_vel_mean": -0.31,
            "table_8_1_noise_log10_h1_mean": -2.85,
            "table_8_1_nonoise_d1_mean": 0.29,
            "table_8_1_nonoise_g1_mean": -0.27,
            "table_8_1_nonoise_log10_r1_pos_mean": 4.08,
            "table_8_1_nonoise_log10_r1_vel_mean": -0.8,
            "table_8_1_nonoise_log10_h1_mean": -3.05,
        },
        check_config=check_config,
        schema=SCHEMA,
        thesis_location="ch. 8.3.1 text, Figs. 8.3-8.5, Table 8.1; appendix Tables 8.2-8.4",
    )
)
