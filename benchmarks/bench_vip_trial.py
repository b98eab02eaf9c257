r"""VIP benchmark: the CPU time of one VIP-diag learning run of ``ch10-balance2-multi``.

One learning run of the I-projection (``iproj``, the fixed-diagonal variant, Fig. 10.5a) with
the sizes of a budget of ``ch10-balance2-multi`` (``--budget``, default ``default``; ``--set
KEY=VALUE`` overrides, as on the command line of ``ocskills reproduce``): pushes
``F ~ U[0, force_max]``, 30 episodes per iteration, each of its 30 distinct situations
estimated by Algorithm 3 from the last ``n_history`` samples. Printed: the CPU time of the
process (``time.process_time``) and the wall time of the run, the CPU time per episode, the
share of it inside :func:`~ocskills.learn.policy_search.contextual.vip_projection.vip_estimate`
(the estimates) and in the roll-outs, and the thesis' 90 min per VIP-diag trial beside it
(``--full`` runs VIP-full instead, thesis 10 h; ch. 10.5.1). ``--profile N`` prints the ``N``
functions with the largest cumulative time (cProfile). Compare CPU times measured on the
same machine in the same conditions; nothing asserts on them.

Run ``python benchmarks/bench_vip_trial.py [--budget B] [--set KEY=VALUE ...] [--full]
[--profile N]``.
"""

from __future__ import annotations

import argparse
import cProfile
import platform
import pstats
import time
from typing import Any

import numpy as np

import ocskills.experiments.ch10_vip.balance2_multi  # noqa: F401  (registers the experiment)
from ocskills.experiments.ch10_vip import balance_setup
from ocskills.experiments.ch10_vip.balance_setup import (
    balance2_task,
    balance2_templates,
    learn_vip,
    make_vip,
    template_space,
)
from ocskills.experiments.framework.registry import get_experiment
from ocskills.learn.policy_search import BoxSpace
from ocskills.learn.policy_search.contextual import vip as vip_module

#: The thesis' time of one trial [s]: VIP-diag 90 min, VIP-full 10 h (ch. 10.5.1).
THESIS_TRIAL_S = {"diag": 5400.0, "full": 36000.0}


class _Timer:
    """Wraps a function and accumulates its CPU time [s]."""

    def __init__(self, fn: Any) -> None:
        self.fn, self.cpu = fn, 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.process_time()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.cpu += time.process_time() - t0


def _parse_sets(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, _, value = item.partition("=")
        out[key] = float(value) if any(c in value for c in ".e") else int(value)
    return out


def run(config: dict[str, Any], full: bool, seed: int) -> dict[str, float]:
    """One learning run; its CPU and wall times [s] and the shares of estimates and roll-outs."""
    task, templates = balance2_task(str(config["push_point"])), balance2_templates()
    f_max = float(config["force_max"])
    n_forces = int(config["single_forces"])
    tests = np.linspace(f_max / n_forces, f_max, n_forces)[:, None]
    search = make_vip(template_space(templates), BoxSpace([0.0], [f_max], names=["force"]),
                      config, "i", full, seed)

    def uniform(rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(0.0, f_max, (n, 1))

    estimate = _Timer(vip_module.vip_estimate)
    rollouts = _Timer(balance_setup.run_push_batch)
    vip_module.vip_estimate, balance_setup.run_push_batch = estimate, rollouts
    try:
        wall0, cpu0 = time.perf_counter(), time.process_time()
        out = learn_vip(search, task, templates, config, uniform, tests, seed)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    finally:
        vip_module.vip_estimate, balance_setup.run_push_batch = estimate.fn, rollouts.fn
    return {"cpu_s": cpu, "wall_s": wall, "estimate_cpu_s": estimate.cpu,
            "rollout_cpu_s": rollouts.cpu, "final_reward": float(out["reward"][-1]),
            "episodes": float(config["n_episodes"])}


def main() -> None:
    """Parse the arguments, run (optionally profiled) and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", default="default")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--full", action="store_true", help="VIP-full instead of VIP-diag")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", type=int, default=0, metavar="N")
    args = parser.parse_args()
    config = {**get_experiment("ch10-balance2-multi").sizes(args.budget), **_parse_sets(args.set)}
    variant = "full" if args.full else "diag"
    print(f"VIP-{variant}, ch10-balance2-multi budget {args.budget!r} "
          f"(n_episodes={config['n_episodes']}, n_history={config['n_history']}, "
          f"popsize={config['popsize']}); python {platform.python_version()}, numpy "
          f"{np.__version__}", flush=True)
    if args.profile:
        prof = cProfile.Profile()
        res = prof.runcall(run, config, args.full, args.seed)
        pstats.Stats(prof).sort_stats("cumulative").print_stats(args.profile)
    else:
        res = run(config, args.full, args.seed)
    n = res["episodes"]
    print(f"CPU {res['cpu_s']:.1f} s (wall {res['wall_s']:.1f} s) for {n:.0f} episodes: "
          f"{1e3 * res['cpu_s'] / n:.1f} ms CPU per episode; estimates "
          f"{100 * res['estimate_cpu_s'] / res['cpu_s']:.0f} %, roll-outs "
          f"{100 * res['rollout_cpu_s'] / res['cpu_s']:.0f} %; final reward "
          f"{res['final_reward']:.1f}")
    print(f"thesis VIP-{variant} trial {THESIS_TRIAL_S[variant]:.0f} s: ours / thesis "
          f"{res['cpu_s'] / THESIS_TRIAL_S[variant]:.3f} (CPU; episodes per thesis trial not "
          f"stated)")


if __name__ == "__main__":
    main()
