r"""FQI benchmark: wall time of one FQI cycle against the number of samples, LAWER vs CE-Tree.

The data set is the pendulum swing-up of ch. 4.5.1 (``pendulum-swingup``, ``c2 = 0.005``,
150-step episodes from random starts with the exploring policy of an untrained LAWER, the angle
wrapped to ``(-pi, pi]``; seeded), cut to ``N`` transitions for each ``N`` of ``--sizes``
(default 1e3, 1e4, 1e5). On the same data, LAWER (``D = diag(30, 3)``, ``D_A = diag(2)``,
``tau = 2``) and CE-Tree (extra-trees, M = 20, CE-max with n_CE = 10, k_CE = 3) each run one
FQI cycle's fit: ``L`` iterations (``--iterations``; the thesis' pendulum uses 150) and the
policy improvement (:meth:`~ocskills.learn.value.FittedQIteration.fit`). Printed per ``N``: the
wall time of that fit for each method, per iteration, and the ratio CE-Tree / LAWER, all from
the same run (the two methods take turns on each data set). Timings are for reading only;
nothing asserts on them.

Run ``python benchmarks/bench_fqi.py [--quick] [--sizes N ...] [--iterations L] [--out F]``.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.io import atomic_write_json
from ocskills.learn.value import (
    FittedQIteration,
    Lawer,
    Transitions,
    WrappedAngles,
    ce_tree,
    collect_transitions,
)
from ocskills.tasks import make_task

SIZES = (1_000, 10_000, 100_000)
QUICK_SIZES = (200, 600)
METHODS = ("lawer", "cetree")


@dataclass(frozen=True)
class Measurement:
    """One method's FQI fit on one data set.

    Attributes
    ----------
    method : str
        ``"lawer"`` or ``"cetree"``.
    n_samples : int
        ``N`` transitions.
    iterations : int
        ``L``.
    seconds : float
        Wall time of the fit (``L`` iterations and the improvement) [s].
    seconds_per_iteration : float
        ``seconds / L`` [s].
    finite : bool
        Whether the last Bellman targets are all finite.
    """

    method: str
    n_samples: int
    iterations: int
    seconds: float
    seconds_per_iteration: float
    finite: bool


def make_learner(method: str, iterations: int, seed: int) -> FittedQIteration:
    """LAWER or CE-Tree with the thesis' pendulum settings (module docstring)."""
    task = make_task("pendulum-swingup", c2=0.005)
    lo, hi = task.control_bounds
    if method == "lawer":
        return Lawer(2, lo, hi, D=[30.0, 3.0], D_A=[2.0], tau=2.0, iterations=iterations,
                     seed=seed)
    return ce_tree(2, lo, hi, iterations=iterations, seed=seed)


def pendulum_data(n_samples: int, seed: int) -> Transitions:
    """``n_samples`` pendulum transitions from random-start episodes (module docstring)."""
    task = make_task("pendulum-swingup", c2=0.005)
    explore = make_learner("lawer", 1, seed).behavior_policy(WrappedAngles(1))
    episodes = math.ceil(n_samples / task.horizon_steps)
    data = collect_transitions(task, explore, 0, episodes, seed, WrappedAngles(1))
    return data.select(np.arange(n_samples))


def measure(method: str, data: Transitions, iterations: int, seed: int) -> Measurement:
    """Time one fit of ``method`` on ``data``."""
    learner = make_learner(method, iterations, seed)
    learner.add(data)
    t0 = time.perf_counter()
    fit = learner.fit()
    seconds = time.perf_counter() - t0
    return Measurement(method, data.n, iterations, seconds, seconds / iterations,
                       bool(np.all(np.isfinite(fit.targets))))


def table(results: Sequence[Measurement]) -> str:
    """The printed table: one row per data-set size."""
    lines = [f"{'N':>8}  {'L':>4}  {'LAWER s':>9}  {'CE-Tree s':>10}  {'LAWER s/it':>11}  "
             f"{'CE-Tree s/it':>13}  {'CE-Tree/LAWER':>14}"]
    lines.append("-" * len(lines[0]))
    by_n: dict[int, dict[str, Measurement]] = {}
    for r in results:
        by_n.setdefault(r.n_samples, {})[r.method] = r
    for n, row in by_n.items():
        law, tree = row["lawer"], row["cetree"]
        lines.append(f"{n:>8}  {law.iterations:>4}  {law.seconds:>9.3f}  {tree.seconds:>10.3f}  "
                     f"{law.seconds_per_iteration:>11.4f}  {tree.seconds_per_iteration:>13.4f}  "
                     f"{tree.seconds / law.seconds:>14.2f}")
    return "\n".join(lines)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"sizes {QUICK_SIZES}, L = 2 (smoke test)")
    parser.add_argument("--sizes", type=int, nargs="+", default=None,
                        help=f"numbers of samples (default {SIZES})")
    parser.add_argument("--iterations", type=int, default=None,
                        help="FQI iterations L per cycle (default 10; --quick: 2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of data and learners")
    parser.add_argument("--out", default=None, help="write the results as JSON to this path")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table (exit code 2 on bad options)."""
    args = parse_args(argv)
    sizes = tuple(args.sizes) if args.sizes else (QUICK_SIZES if args.quick else SIZES)
    iterations = args.iterations if args.iterations is not None else (2 if args.quick else 10)
    if iterations < 1 or any(n < 2 for n in sizes):
        print(f"error: need --iterations >= 1 and sizes >= 2, got {iterations}, {sizes}",
              file=sys.stderr)
        return 2
    print(f"FQI cycle on pendulum data: L = {iterations}, sizes {sizes}, seed {args.seed}, "
          f"python {platform.python_version()}")
    results: list[Measurement] = []
    for n in sizes:
        try:
            data = pendulum_data(n, args.seed)
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        results.extend(measure(m, data, iterations, args.seed) for m in METHODS)
    print(table(results))
    if args.out:
        atomic_write_json(args.out, {"config": {"sizes": list(sizes), "iterations": iterations,
                                                "seed": args.seed},
                                     "results": [asdict(r) for r in results]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
