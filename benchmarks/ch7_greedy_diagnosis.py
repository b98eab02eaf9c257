"""Diagnosis of the MT greedy policy of ``ch7-swingup1`` (README, "Motion templates (ch. 7)").

Runs the MT learning cycles of ``ch7-swingup1`` (its ``default`` budget with ``--set``
overrides) and after every cycle inspects the first decisions of the greedy episode: the
effective number of samples behind the greedy choice (``(sum w u)^2 / sum (w u)^2``), the
neighbors with ``w > 0.1``, whether the local linear greedy parameters were clipped to the box,
the best tried parameters nearby, ``V^p`` against the local maximum of the targets (the bound of
eq. (4.16)) and against the discounted return actually realized from that decision.

    python benchmarks/ch7_greedy_diagnosis.py tree --set cycles=6 --set episodes=10 \
        --set iterations=10 --set n_opt=200 --set m_opt=100
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from ocskills.experiments.ch07_templates.learners import horizon_steps, mt_learner
from ocskills.experiments.framework.registry import get_experiment
from ocskills.learn.regression.kernel_lwr import kernel_lwr, local_max
from ocskills.learn.value import SmdpLawer, WrappedAngles
from ocskills.learn.value.smdp_collect import collect_template_transitions
from ocskills.movement.templates import TemplateEpisode, run_episode
from ocskills.tasks import make_task


def inspect(learner: SmdpLawer, episode: TemplateEpisode, beta: float, dt: float, n_show: int
            ) -> list[dict[str, Any]]:
    """One row per greedy decision (the first ``n_show``), see the module docstring."""
    rows: list[dict[str, Any]] = []
    obs, templates = WrappedAngles(1), learner.templates
    gamma = np.exp(-beta * dt)
    u_last = np.zeros(1)
    for k, seg in enumerate(episode.segments[:n_show]):
        z = np.concatenate([obs(seg.states[0]), u_last])
        model = learner.lawer_models[seg.template]
        f = model.fitted
        if f is None:
            continue
        zp = templates.template_state(seg.template, z[None, :])
        kernel = model._state_kernel(f.trees, zp, f.states)
        w = kernel.toarray()[0]
        wu = w * f.activations
        near = w > 0.1
        v, mu = model.greedy(zp)
        raw = kernel_lwr(kernel, f.states, f.params, zp, f.activations).value[0]
        rest = np.concatenate([s.step_costs for s in episode.segments[k:]])
        best = int(np.flatnonzero(near)[np.argmax(f.targets[near])]) if near.any() else None
        rows.append({
            "template": templates.names[seg.template], "n": int(f.states.shape[0]),
            "n_eff": float(wu.sum() ** 2 / max(float((wu**2).sum()), 1e-300)),
            "near": int(near.sum()), "value": float(v[0]),
            "local_max": float(local_max(kernel, f.targets, 1e-3)[0]),
            "realized": -float(np.sum(rest * gamma ** np.arange(rest.size))),
            "clipped": bool(np.any((raw < model.lower) | (raw > model.upper))),
            "greedy": np.round(mu[0], 2).tolist(),
            "best_tried": None if best is None else np.round(f.params[best], 2).tolist(),
        })
        u_last = seg.controls[-1].copy()
    return rows


def main() -> None:
    """Run the cycles and print one JSON line per cycle."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kernel", choices=("tree", "gauss"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--show", type=int, default=8, help="decisions inspected per cycle")
    args = parser.parse_args()
    config = dict(get_experiment("ch7-swingup1").budgets["default"])
    for item in args.set:
        key, value = item.split("=", 1)
        try:
            config[key] = json.loads(value)
        except json.JSONDecodeError:
            config[key] = value  # a bare string (a choice such as "full")
    task = make_task("pendulum-swingup", c2=float(config["c2"]))
    learner = mt_learner(config, args.kernel, args.seed)
    obs, n = WrappedAngles(1), horizon_steps(task, config)
    gen = np.random.default_rng(args.seed)
    beta = float(config["beta"])
    full = str(config["final_template"]) == "full"
    for c in range(int(config["cycles"])):
        for count, explore in ((int(config["episodes"]), True), (1, False)):
            data, _ = collect_template_transitions(task, learner.templates,
                                                   learner.decider(obs, explore), count, beta,
                                                   gen, obs, n, full)
            learner.add(data)
        learner.fit()
        episode = run_episode(task, learner.templates, learner.decider(obs, False), gen,
                              max_steps=n, finish_final=full)
        print(json.dumps({"cycle": c, "return": -float(np.sum(episode.step_costs[:n])),
                          "decisions": inspect(learner, episode, beta, task.dt, args.show)}),
              flush=True)


if __name__ == "__main__":
    main()
