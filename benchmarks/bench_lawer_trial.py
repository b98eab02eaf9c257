r"""LAWER benchmark: one whole pendulum learning trial, split into its phases.

The trial of ``ch4-pendulum`` for LAWER (ch. 4.5.1: ``c2 = 0.005``, ``D = diag(30, 3)``,
``D_A = diag(2)``, ``tau = 2``, 5 + 5 episodes of 150 steps per cycle, ``gamma = 0.99``); by
default with the thesis' counts (the ``paper`` budget: 30 cycles of ``L = 150`` iterations,
45 000 transitions at the end). Printed per cycle and in total: the wall time of data
collection, of the FQI fit and of the greedy evaluation, and the greedy return; at the end
the total against the thesis' LAWER trial (2780 s on a 3.2 GHz Pentium 4, ch. 4.6) as a ratio,
and, with ``--reference``, against the same trial with the weighted ``V`` fits of the numpy
reference path in place of the compiled kernels (same run, same machine). ``--threads T``
runs the neighbour searches and the compiled kernels on ``T`` threads (the experiments run
trials side by side with one each). Besides the wall time, the CPU time of the process is
printed: on a shared machine it is the steadier measure of the work done. Timings are for
reading only; nothing asserts on them.

Run ``python benchmarks/bench_lawer_trial.py [--cycles C] [--iterations L] [--reference]
[--threads T] [--seed S] [--out F]``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from ocskills.core.io import atomic_write_json
from ocskills.learn.value import CycleRecord, Lawer, WrappedAngles
from ocskills.tasks import make_task

#: The thesis' wall time of one LAWER pendulum trial [s] (ch. 4.6, 3.2 GHz Pentium 4).
THESIS_TRIAL_S = 2780.0


@dataclass(frozen=True)
class Trial:
    """A learning trial's timings.

    Attributes
    ----------
    path : str
        ``"compiled"`` or ``"numpy"`` (the arithmetic of the fits).
    seconds, collect_s, fit_s, evaluate_s : float
        Total wall time and its phases [s].
    cpu_s : float
        CPU time of the process during the trial (all threads) [s].
    final_return : float
        Greedy return after the last cycle.
    n_samples : int
        Transitions at the end.
    """

    path: str
    seconds: float
    collect_s: float
    fit_s: float
    evaluate_s: float
    cpu_s: float
    final_return: float
    n_samples: int


def run_trial(
    cycles: int, iterations: int, seed: int, compiled: bool, threads: int = 1
) -> list[CycleRecord]:
    """One LAWER trial on the pendulum (module docstring)."""
    task = make_task("pendulum-swingup", c2=0.005)
    lo, hi = task.control_bounds
    lawer = Lawer(2, lo, hi, D=[30.0, 3.0], D_A=[2.0], tau=2.0, iterations=iterations, seed=seed,
                  compiled=compiled, threads=threads)
    return lawer.learn(task, cycles, 5, 5, WrappedAngles(1))


def summarize(path: str, records: Sequence[CycleRecord], cpu_s: float) -> Trial:
    """Totals of a trial's cycle records and its CPU time [s]."""
    return Trial(path, sum(r.wall_time_s for r in records), sum(r.collect_s for r in records),
                 sum(r.fit_s for r in records), sum(r.evaluate_s for r in records), cpu_s,
                 records[-1].greedy_return, records[-1].n_samples)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--cycles", type=int, default=30, help="cycles (thesis: 30)")
    parser.add_argument("--iterations", type=int, default=150, help="L per cycle (thesis: 150)")
    parser.add_argument("--reference", action="store_true",
                        help="also run the trial with the numpy reference arithmetic")
    parser.add_argument("--threads", type=int, default=1,
                        help="threads of the searches and compiled kernels (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the learner")
    parser.add_argument("--out", default=None, help="write the results as JSON to this path")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the trial(s) and print the tables (exit code 2 on bad options)."""
    args = parse_args(argv)
    if args.cycles < 1 or args.iterations < 1 or args.threads < 1:
        print(f"error: need --cycles, --iterations and --threads >= 1, got {args.cycles}, "
              f"{args.iterations}, {args.threads}", file=sys.stderr)
        return 2
    print(f"LAWER pendulum trial: {args.cycles} cycles, L = {args.iterations}, seed {args.seed}, "
          f"{args.threads} thread(s), python {platform.python_version()}")
    trials = []
    for compiled in (True, False) if args.reference else (True,):
        path = "compiled" if compiled else "numpy"
        t0, c0 = time.perf_counter(), time.process_time()
        records = run_trial(args.cycles, args.iterations, args.seed, compiled, args.threads)
        cpu = time.process_time() - c0
        print(f"\n[{path}] {time.perf_counter() - t0:.1f} s, CPU {cpu:.1f} s")
        print(f"{'cycle':>5}  {'N':>6}  {'collect s':>9}  {'fit s':>7}  {'eval s':>7}  "
              f"{'return':>8}")
        for r in records:
            print(f"{r.cycle:>5}  {r.n_samples:>6}  {r.collect_s:>9.2f}  {r.fit_s:>7.2f}  "
                  f"{r.evaluate_s:>7.2f}  {r.greedy_return:>8.2f}")
        trials.append(summarize(path, records, cpu))
    print(f"\n{'path':>9}  {'total s':>8}  {'collect':>8}  {'fit':>8}  {'eval':>8}  "
          f"{'CPU s':>8}  {'thesis / ours':>13}")
    for t in trials:
        print(f"{t.path:>9}  {t.seconds:>8.1f}  {t.collect_s:>8.1f}  {t.fit_s:>8.1f}  "
              f"{t.evaluate_s:>8.1f}  {t.cpu_s:>8.1f}  {THESIS_TRIAL_S / t.seconds:>13.1f}")
    if len(trials) == 2:
        print(f"numpy / compiled total: {trials[1].seconds / trials[0].seconds:.2f}, "
              f"fit: {trials[1].fit_s / trials[0].fit_s:.2f}, "
              f"CPU: {trials[1].cpu_s / trials[0].cpu_s:.2f}")
    if args.out:
        atomic_write_json(args.out, {"config": vars(args), "trials": [asdict(t) for t in trials]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
