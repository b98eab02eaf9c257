"""Figure of ``ch6-vs-jpi``: the CoP on the growing rectangles with both controllers."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure

#: Label and style of each controller.
STYLES = {"ks": ("kinematic synergies", "b-"), "jpi": ("online JPI", "g--")}


def vs_jpi_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                   out_dir: Path) -> list[Path]:
    """``ch6_vs_jpi.png``: per trial the CoP paths (top) and the CoP error over time (bottom)."""
    fig = new_figure(figsize=(5 * len(records), 8))
    for col, rec in enumerate(records):
        top = fig.add_subplot(2, len(records), col + 1)
        bottom = fig.add_subplot(2, len(records), len(records) + col + 1)
        half = rec["half_cm"]
        top.add_patch(_rectangle(half))
        for name, (label, style) in STYLES.items():
            run = rec[name]
            cop = np.array(run["cop"]).reshape(-1, 2) * 100
            ref = np.array(run["reference"]).reshape(-1, 2) * 100
            top.plot(cop[:, 1], cop[:, 0], style, lw=0.8, label=label)
            limit = "stood" if run["limit"] is None else f"fell, limit {run['limit']:.3g}"
            error = np.linalg.norm(cop - ref, axis=1)
            bottom.plot(run["t"], error, style, label=f"{label} ({limit}; "
                        f"{run['step_time_us']:.0f} us/step)")
        top.plot(ref[:, 1], ref[:, 0], "k:", lw=0.6, label="reference")
        top.set_xlabel("y (sideways) [cm]")
        top.set_ylabel("x (forward) [cm]")
        top.set_aspect("equal")
        top.set_title(f"growing {rec['kind']}")
        top.legend(fontsize=7)
        bottom.set_xlabel("t [s]")
        bottom.set_ylabel("|CoP - reference| [cm]")
        bottom.legend(fontsize=7)
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    return [save_figure(fig, out_dir / "ch6_vs_jpi.png")]


def _rectangle(half: Sequence[float]) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((-half[1], -half[0]), 2 * half[1], 2 * half[0], fill=False, color="gray",
                     linestyle=":")
