r"""Planner benchmark: our iLQG and AICO against crocoddyl 3.1.0 BoxFDDP, measured in one run.

All planners solve the same problem (:mod:`bench_problem`: by default ``balancer4``, ``T = 500``,
``dt = 10 ms``, semi-implicit Euler, push ``F = 10 N s``, quadratic regulation cost, torque
limits 70/500/500/250 N m, the clipped-LQR initial guess; ``--robots`` and ``--horizons`` run
a grid of such problems on ``balancer4``, ``balancer2`` and ``pendulum``); the peer is built in
:mod:`crocoddyl_peer`. Our planners run on their compiled path (the default) and, as the rows
``... reference``, on the numpy reference path. ``--batch N`` also plans a policy search's
batch of ``N`` PMP candidates on both paths (:mod:`planner_batch`).

Measured per planner (medians over ``--repeats`` timed rounds after one warm-up run; the
planners take turns within each round): wall time per iteration (solve time / iterations) and
its ratio to crocoddyl's (ours / crocoddyl), iterations to each planner's own convergence
criterion and to within 1e-5 (relative) of the best final cost, the final cost evaluated with
ONE cost function (our ``QuadraticCost``) on each solution's trajectory with the controls
clipped to the limits, the dynamics defect of that trajectory, and the share of the solve time
spent in linearization (dynamics and cost derivatives), the backward pass (AICO: the message
sweep) and the forward pass / line search (AICO: simulation of the new mode). Timings are for
reading only; nothing asserts on them.

Run ``python benchmarks/bench_planners.py [--quick] [--no-peer] [--robots ...] [--horizons ...]
[--batch N] [--out results.json]``.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from importlib import metadata
from typing import NamedTuple

import numpy as np
from bench_problem import QUICK, ROBOTS, BenchConfig, BenchProblem, Run, build_problem, evaluate
from crocoddyl_peer import load_crocoddyl, run_crocoddyl
from planner_batch import format_batch, run_batch

from ocskills.control import (
    AicoOptions,
    ILQGOptions,
    OptimalControlProblem,
    PhaseTimings,
    solve,
)
from ocskills.control.dynamics.compiled_dynamics import compiled_dynamics
from ocskills.core.exceptions import MissingDependencyError
from ocskills.core.io import atomic_write_json

PHASES = ("linearize", "backward", "forward")
#: Relative distance to the best final cost that counts as "reached" for ``iters_to_tol``
#: (AICO's penalty-based torque limits end about 1e-6 above the box-constrained optimum).
COST_TOL = 1e-5
PEER = "crocoddyl BoxFDDP"


@dataclass
class Measurement:
    """Summary of one planner over the timed repeats."""

    planner: str
    iterations: int
    converged: bool
    cost: float
    native_cost: float
    defect: float
    limit_excess: float  # [N m], largest |u| beyond the limits before clipping
    seconds_per_iter: float
    total_seconds: float
    phase_shares: dict[str, float]
    cost_history: list[float] = field(repr=False)
    iters_to_tol: int | None = None
    ratio_to_peer: float | None = None


Runner = Callable[[BenchProblem], Run]


# -- our planners ----------------------------------------------------------------------------


def phases_of(timings: PhaseTimings) -> dict[str, float]:
    """Benchmark phases of a plan's timings: linearization includes the cost expansion."""
    return {"linearize": timings.linearize + timings.cost_expansion,
            "backward": timings.backward, "forward": timings.forward}


def run_ilqg(problem: BenchProblem, compiled: bool = True) -> Run:
    """iLQG with box limits; phases from ``plan.info.timings``."""
    lim = problem.u_limit
    ocp = OptimalControlProblem(problem.dynamics, problem.cost, problem.x0, u_bounds=(-lim, lim))
    start = time.perf_counter()
    plan = solve(ocp, ILQGOptions(max_iter=problem.config.max_iter, compiled=compiled),
                 init=problem.U0)
    wall = time.perf_counter() - start
    return Run(plan.x, plan.u, plan.iterations, plan.converged, plan.cost,
               list(plan.cost_history), wall, phases_of(plan.info.timings))


def run_aico(problem: BenchProblem, compiled: bool = True) -> Run:
    """AICO with the torque-limit extension (beliefs off: the controller does not need them).

    Phases from ``plan.info.timings``: the dynamics' linearization and the local cost model
    (task messages and control priors), the message sweep (backward messages and controller)
    and the simulation of the new mode.
    """
    lim = problem.u_limit
    ocp = OptimalControlProblem(problem.dynamics, problem.cost, problem.x0, u_bounds=(-lim, lim))
    options = AicoOptions(max_iter=problem.config.max_iter, compute_beliefs=False,
                          compiled=compiled)
    start = time.perf_counter()
    plan = solve(ocp, options, init=(problem.X0, problem.U0))
    wall = time.perf_counter() - start
    return Run(plan.x, plan.u, plan.iterations, plan.converged, plan.info.task_cost,
               list(plan.cost_history), wall, phases_of(plan.info.timings))


# -- measurement -----------------------------------------------------------------------------


def shares(phases: dict[str, float], wall: float) -> dict[str, float]:
    """Fraction of ``wall`` per phase, plus ``other`` (the rest)."""
    out = {k: phases.get(k, float("nan")) / wall for k in PHASES}
    out["other"] = 1.0 - sum(out.values())
    return out


class Planner(NamedTuple):
    """A planner under test; ``profile`` (crocoddyl) gives the phases from an extra run."""

    name: str
    run: Runner
    profile: Runner | None = None


def summarize(planner: Planner, runs: Sequence[Run], problem: BenchProblem) -> Measurement:
    """Medians of time per iteration and total time; costs of the last run's solution.

    The phase shares come from the run with the median time per iteration, or from an extra
    profiled run for a planner with ``profile`` (its profiler slows the solver down).
    """
    per_iter = [r.wall / max(r.iterations, 1) for r in runs]
    median_run = runs[int(np.argsort(per_iter)[len(runs) // 2])]
    phase_run = median_run if planner.profile is None else planner.profile(problem)
    last = runs[-1]
    cost, defect, excess = evaluate(problem, last.X, last.U)
    return Measurement(
        planner=planner.name, iterations=last.iterations, converged=last.converged, cost=cost,
        native_cost=last.native_cost, defect=defect, limit_excess=excess,
        seconds_per_iter=statistics.median(per_iter),
        total_seconds=statistics.median(r.wall for r in runs),
        phase_shares=shares(phase_run.phases, phase_run.wall), cost_history=last.cost_history)


def measure(planners: Sequence[Planner], problem: BenchProblem) -> list[Measurement]:
    """One warm-up run each, then ``repeats`` rounds of timed runs, interleaved.

    Interleaving the planners within each round keeps the ratios fair when the machine's
    load changes during the benchmark.
    """
    cfg = problem.config
    if cfg.warmup:
        for planner in planners:
            planner.run(problem)
    runs: dict[str, list[Run]] = {p.name: [] for p in planners}
    for _ in range(cfg.repeats):
        for planner in planners:
            runs[planner.name].append(planner.run(problem))
    return [summarize(p, runs[p.name], problem) for p in planners]


def finish(measurements: list[Measurement]) -> None:
    """Fill ``iters_to_tol`` (vs the best final cost) and the ratios to the peer."""
    best = min(m.cost for m in measurements)
    peer = next((m for m in measurements if m.planner == PEER), None)
    for m in measurements:
        hits = [i for i, c in enumerate(m.cost_history) if c <= best + COST_TOL * abs(best)]
        m.iters_to_tol = hits[0] if hits else None
        if peer is not None:
            m.ratio_to_peer = m.seconds_per_iter / peer.seconds_per_iter


# -- output ----------------------------------------------------------------------------------

COLUMNS = ("planner", "iters", "conv", "to 1e-5", "cost", "defect", "ms/iter", "/croc",
           "total s", "lin %", "bwd %", "fwd %", "other %")


def _row(m: Measurement) -> list[str]:
    def pct(key: str) -> str:
        v = m.phase_shares.get(key, float("nan"))
        return "-" if not np.isfinite(v) else f"{100 * v:.0f}"

    return [m.planner, str(m.iterations), "yes" if m.converged else "no",
            "-" if m.iters_to_tol is None else str(m.iters_to_tol), f"{m.cost:.6g}",
            f"{m.defect:.1e}", f"{1e3 * m.seconds_per_iter:.2f}",
            "-" if m.ratio_to_peer is None else f"{m.ratio_to_peer:.2f}",
            f"{m.total_seconds:.3f}", pct("linearize"), pct("backward"), pct("forward"),
            pct("other")]


def format_table(measurements: Sequence[Measurement]) -> str:
    """Plain-text table, one row per planner."""
    rows = [list(COLUMNS)] + [_row(m) for m in measurements]
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS))]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                       for i, (c, w) in enumerate(zip(r, widths, strict=True))) for r in rows]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def environment(with_peer: bool) -> dict[str, str]:
    """Package versions and CPU count of this run (every solver runs single-threaded)."""
    names = ["numpy", "scipy", "casadi", "pin"] + (["crocoddyl"] if with_peer else [])
    env = {name: metadata.version(name) for name in names}
    env["python"] = platform.python_version()
    env["cpus"] = str(os.cpu_count())
    return env


def describe(problem: BenchProblem, env: dict[str, str]) -> str:
    """One paragraph naming the problem, the measurement and the environment."""
    c = problem.config
    versions = ", ".join(f"{k} {v}" for k, v in env.items())
    return (f"{c.robot}: T = {c.horizon}, dt = {1e3 * c.dt:g} ms, semi-implicit Euler, push "
            f"F = {c.push:g} N s, |u| <= {problem.u_limit.tolist()} N m; cost dt*diag("
            f"{c.angle_weight:g}, {c.velocity_weight:g}) / dt*{c.control_weight:g} I / final "
            f"diag({c.final_angle_weight:g}, {c.final_velocity_weight:g}); init: clipped LQR.\n"
            f"Time per iteration: median of {c.repeats} run(s); cost: our QuadraticCost on each "
            f"solution (controls clipped); to 1e-5: iterations to reach the best cost + 1e-5 "
            f"relative; /croc: ours / crocoddyl per iteration.\n{versions}")


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Command-line options."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"tiny smoke run (T = {QUICK.horizon}, {QUICK.max_iter} iterations)")
    parser.add_argument("--no-peer", action="store_true",
                        help="run only our planners (crocoddyl not needed)")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per planner")
    parser.add_argument("--robots", nargs="+", choices=ROBOTS, default=None,
                        help="robots of the grid (default balancer4)")
    parser.add_argument("--horizons", nargs="+", type=int, default=None,
                        help="horizons T of the grid (default 500; --quick: 20)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the reference-path rows of our planners")
    parser.add_argument("--batch", type=int, default=0,
                        help="also plan a batch of this many PMP candidates on both paths")
    parser.add_argument("--out", default=None, help="write the results as JSON to this path")
    return parser.parse_args(argv)


def planners_of(args: argparse.Namespace) -> list[Planner]:
    """Our planners (compiled, and the reference path unless ``--no-reference``), the peer."""
    planners = [Planner("iLQG", run_ilqg), Planner("AICO", run_aico)]
    if not args.no_reference:
        planners += [Planner("iLQG reference", functools.partial(run_ilqg, compiled=False)),
                     Planner("AICO reference", functools.partial(run_aico, compiled=False))]
    if not args.no_peer:
        planners.append(Planner(PEER, run_crocoddyl, functools.partial(run_crocoddyl,
                                                                        profile=True)))
    return planners


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the tables; exit code 2 if crocoddyl is missing."""
    args = parse_args(argv)
    config = QUICK if args.quick else BenchConfig()
    if args.repeats is not None:
        config = BenchConfig(**{**asdict(config), "repeats": max(1, args.repeats)})
    if not args.no_peer:
        try:
            load_crocoddyl()
        except MissingDependencyError as exc:
            print(f"{exc}; or run with --no-peer", file=sys.stderr)
            return 2
    env = environment(not args.no_peer)
    cases = []
    for robot in args.robots or [config.robot]:
        for horizon in args.horizons or [config.horizon]:
            case = BenchConfig(**{**asdict(config), "robot": robot, "horizon": horizon})
            problem = build_problem(case)
            fast = compiled_dynamics(problem.dynamics)
            if fast is not None:  # compile (or load) the C Jacobians before timing
                fast.compile_c()
            results = measure(planners_of(args), problem)
            finish(results)
            print(describe(problem, env))
            print(format_table(results), end="\n\n", flush=True)
            cases.append({"config": asdict(case), "results": [asdict(m) for m in results]})
    batch = None
    if args.batch > 0:
        result = run_batch(args.batch, config.repeats)
        print(format_batch(result))
        batch = asdict(result)
    if args.out:
        atomic_write_json(args.out, {"environment": env, "cases": cases, "batch": batch})
    return 0


if __name__ == "__main__":
    sys.exit(main())
