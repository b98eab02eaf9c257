"""The ch. 10 cannon figure: median learning curves of the test miss distance per method."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure


def cannon_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, Any], out_dir: Path
) -> list[Path]:
    """``ch10_cannon.png``: median (line) and quartiles (band) over the trials per method."""
    fig = new_figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for i, (method, run) in enumerate(records[0]["runs"].items()):
        curves = np.array([r["runs"][method]["distance"] for r in records], dtype=np.float64)
        x = np.asarray(run["episodes"])
        lo, med, hi = np.percentile(curves, [25, 50, 75], axis=0)
        ax.plot(x, med, color=f"C{i}", label=method)
        ax.fill_between(x, lo, hi, color=f"C{i}", alpha=0.2)
    ax.set_yscale("log")
    if "fd" in records[0]["runs"]:  # the FD gradient runs 1e4-1e5 episodes, VIP hundreds
        ax.set_xscale("symlog", linthresh=100.0)
    ax.set_xlabel("episodes")
    ax.set_ylabel("mean miss distance on the test contexts [m]")
    ax.set_title(f"cannon, median over {len(records)} trial(s)")
    ax.legend(fontsize=8)
    return [save_figure(fig, out_dir / "ch10_cannon.png")]
