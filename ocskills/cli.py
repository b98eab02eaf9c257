"""The ``ocskills`` command line.

Subcommands::

    ocskills list                     experiments, one-line descriptions and budgets
    ocskills reproduce NAME [...]     run (or resume) an experiment, print the summary table
    ocskills demo [--out DIR]         run the demo experiment
    ocskills models [--write]         list the built-in robots; --write regenerates models/*.urdf
    ocskills --version

``--plugin MODULE_OR_FILE`` (repeatable, on ``list``, ``reproduce`` and ``demo``) imports a
module or ``.py`` file that registers more experiments before the command runs.

``reproduce --set KEY=VALUE`` (repeatable) replaces one entry of the budget's configuration
(the keys ``ocskills list`` prints); VALUE is JSON, or a plain string if it is not valid JSON.

Exit codes: 0 success; 2 for a user error (unknown name, bad option value, unwritable
``--out``, a folder holding another configuration or locked by another run, a missing optional
dependency, an unreachable Ray cluster), reported as one ``error: ...`` line on stderr; 1 for
any other failure (a failing trial, a solver error); 130 after SIGINT (Ctrl-C) and 143 after
SIGTERM, both handled alike: the workers are stopped, finished trials are kept.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import traceback
from collections.abc import Iterator, Sequence
from types import FrameType
from typing import TYPE_CHECKING

import ocskills
from ocskills.core.exceptions import OcskillsError

if TYPE_CHECKING:
    from ocskills.experiments.framework.runner import RunResult


def _user_error(exc: BaseException) -> bool:
    """Whether ``exc`` is the user's mistake (exit code 2) rather than a failure (exit 1)."""
    return isinstance(exc, OcskillsError) and isinstance(
        exc, ValueError | LookupError | OSError | ImportError
    )


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C's KeyboardInterrupt."""


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Handle SIGTERM like SIGINT while the command runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    notes = getattr(exc, "__notes__", None) or []
    return "; ".join([text or type(exc).__name__, *(" ".join(n.split()) for n in notes)])


def _load_plugins(args: argparse.Namespace) -> None:
    from ocskills.experiments.framework.registry import load_plugin

    for spec in getattr(args, "plugin", None) or []:
        load_plugin(spec)


def _cmd_list(args: argparse.Namespace) -> int:
    from ocskills.experiments.framework.experiment import BUDGET_NAMES
    from ocskills.experiments.framework.registry import all_experiments

    _load_plugins(args)
    experiments = all_experiments()
    if not experiments:
        print("no experiments registered")
        return 0
    for exp in experiments:
        print(f"{exp.name}\n    {exp.description}")
        for budget in BUDGET_NAMES:
            print(f"    {budget:<8} {exp.budget_summary(budget)}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ocskills.experiments.framework.overrides import parse_assignments
    from ocskills.experiments.framework.runner import run_experiment

    overrides = parse_assignments(args.set or [])
    _load_plugins(args)
    result = run_experiment(
        args.name,
        budget=args.budget,
        trials=args.trials,
        seed=args.seed,
        executor=args.executor,
        workers=args.workers,
        out_dir=args.out,
        progress=None if not args.no_progress else False,
        overrides=overrides,
    )
    _print_result(result)
    return 0


def _print_result(result: RunResult) -> None:
    """Print the run's header line, the summary table and the written files."""
    from ocskills.experiments.framework.overrides import format_assignments
    from ocskills.experiments.framework.summary import format_summary

    cfg = result.config
    resumed = f", {result.n_resumed} resumed" if result.n_resumed else ""
    changed = f", set {' '.join(format_assignments(cfg.overrides))}" if cfg.overrides else ""
    print(
        f"{cfg.experiment}: budget {cfg.budget}{changed}, seed {cfg.seed}, {cfg.n_trials} "
        f"trials{resumed}, {result.wall_time_s:.1f} s"
    )
    print(format_summary(result.metrics, result.reference))
    if result.experiment.thesis_location and result.reference:
        print(f"thesis reference: {result.experiment.thesis_location}")
    print(f"results: {result.results_path}")
    for fig in result.figures:
        print(f"figure:  {fig}")


def _cmd_demo(args: argparse.Namespace) -> int:
    from ocskills.experiments.demo.run import run_demo

    _load_plugins(args)
    _print_result(run_demo(args.out))
    return 0


def _cmd_models(args: argparse.Namespace) -> int:
    from ocskills.robots.catalog import robot_names, robot_spec

    for name in robot_names():
        print(f"{name:<16} {robot_spec(name).description}")
    if args.write:
        from ocskills.robots.model_files import write_models

        for path in write_models():
            print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``ocskills``."""
    parser = argparse.ArgumentParser(
        prog="ocskills", description="Reproduce the thesis' experiments with ocskills."
    )
    parser.add_argument("--version", action="version", version=f"ocskills {ocskills.__version__}")
    plugin = argparse.ArgumentParser(add_help=False)
    plugin.add_argument(
        "--plugin",
        action="append",
        metavar="MODULE_OR_FILE",
        help="import a module or .py file that registers experiments (repeatable)",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", parents=[plugin], help="list the experiments and their budgets")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser(
        "reproduce",
        parents=[plugin],
        help="run or resume an experiment",
        description="Run an experiment with the configuration of a budget, or resume it\n"
        "in the same --out folder.",
        epilog="examples:\n"
        "  ocskills reproduce demo --budget smoke --set 'forces=[5,25]' --set duration=2\n"
        "  ocskills reproduce ch8-balance4 --set push_model=shoulder --set trials=1\n"
        "A folder holding a run of another configuration (budget, trials, seed or --set\n"
        "values) is refused: choose another --out.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", help="experiment name (see `ocskills list`)")
    p.add_argument("--budget", default="default", help="smoke, default (default) or paper")
    p.add_argument("--trials", type=int, default=None, help="number of trials (>= 1)")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="replace one entry of the budget's configuration (keys: see `ocskills list`); "
        "repeatable. VALUE is JSON (10, 0.01, true, [10,15], {\"a\": 1}) or else a plain "
        "string (push_model=shoulder), and must have the type of the budget's value (an "
        "integer may replace a number, anything may replace null). --set trials=N is "
        "--trials N; both with different values is an error",
    )
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--executor", default="process", help="serial, process (default) or ray")
    p.add_argument("--workers", type=int, default=None, help="parallel workers (default <= 2)")
    p.add_argument("--out", default="results", help="output folder (default ./results)")
    p.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("demo", parents=[plugin], help="run the demo experiment")
    p.add_argument("--out", default="results", help="output folder (default ./results)")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("models", help="list the built-in robots")
    p.add_argument("--write", action="store_true", help="(re)write models/*.urdf from the specs")
    p.set_defaults(func=_cmd_models)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 failure, 2 user error)."""
    args = build_parser().parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")  # headless figures, also in worker processes
    try:
        with _sigterm_as_interrupt():
            return int(args.func(args))
    except OcskillsError as exc:
        if _user_error(exc):
            print(f"error: {_one_line(exc)}", file=sys.stderr)
            return 2
        details = getattr(exc, "details", "")
        if not details and exc.__cause__ is not None:
            details = "".join(traceback.format_exception(exc))
        if details:
            print(details.rstrip(), file=sys.stderr)
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print("error: interrupted; finished trials are kept, run again to resume", file=sys.stderr)
        return 128 + int(signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


if __name__ == "__main__":
    sys.exit(main())
