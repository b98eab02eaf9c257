"""``ocskills demo``: run the experiment registered as ``"demo"``."""

from __future__ import annotations

import os

from ocskills.experiments.framework.runner import RunResult, run_experiment

DEMO_NAME = "demo"


def run_demo(
    out_dir: str | os.PathLike[str] = "results",
    *,
    budget: str = "default",
    executor: str = "process",
    progress: bool | None = None,
) -> RunResult:
    """Run the ``demo`` experiment and return its result (``.results_path``, ``.figures``).

    Raises
    ------
    UnknownNameError
        If no experiment named ``"demo"`` is registered (the message lists the valid names).
    """
    return run_experiment(
        DEMO_NAME, budget=budget, executor=executor, out_dir=out_dir, progress=progress
    )
