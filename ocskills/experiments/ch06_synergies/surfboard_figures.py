"""Figure of ``ch6-surfboard`` (thesis Fig. 6.10): platform tilts, CoP and synergy parameters."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.ch06_synergies.snapshots import snapshot_figure
from ocskills.experiments.ch06_synergies.video import video_from_record
from ocskills.experiments.framework.figures import new_figure, save_figure


def surfboard_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                      out_dir: Path) -> list[Path]:
    """``ch6_surfboard.png`` (the first trial; x left, y right), the snapshots and the video.

    ``ch6_surfboard_snapshots.png`` (Fig. 6.11) and ``ch6_surfboard.gif`` (if the records have
    the video's states: the first trial that fell without control, else the first) are skipped
    where no OpenGL context can be made.
    """
    rec = records[0]
    fig = new_figure(figsize=(11, 8))
    half = rec["half_cm"]
    labels = ("x (forward)", "y (sideways; the thesis' z)")
    for col in range(2):
        axes = [fig.add_subplot(3, 2, 2 * row + col + 1) for row in range(3)]
        axes[0].plot(rec["tilts_t"], np.degrees(np.array(rec["tilts"])[:, 1 - col]), "k")
        axes[0].set_ylabel(f"tilt about {'y' if col == 0 else 'x'} [deg]")
        axes[0].set_title(labels[col])
        for name, style in (("with", "b-"), ("without", "r--")):
            run = rec[name]
            t = np.array(run["t"])
            cop = np.array(run["cop"]).reshape(-1, 2) * 100
            axes[1].plot(t, cop[:, col], style, label=f"{name} control")
            axes[2].plot(t, np.array(run["s"]).reshape(-1, 2)[:, col], style)
            if run["fall_time"] is not None:
                axes[1].plot([run["fall_time"]], [cop[-1, col]], "k*", markersize=12)
        for sign in (-1, 1):
            axes[1].axhline(sign * half[col], color="gray", linestyle=":")
        axes[1].set_ylabel("mCoP [cm]")
        axes[2].set_ylabel("s")
        axes[2].set_xlabel("t [s]")
        for ax in axes:
            for wind in rec["winds"]:
                ax.axvspan(wind[1], min(wind[2], rec["tilts_t"][-1]), color="0.9")
            ax.grid(alpha=0.3)
        axes[1].legend(fontsize=8)
    paths = [save_figure(fig, out_dir / "ch6_surfboard.png")]
    shots = rec["snapshots"]
    if shots["t"]:
        path = snapshot_figure("ch6-surfboard", np.array(shots["qpos"]), shots["t"],
                               "with control", out_dir / "ch6_surfboard_snapshots.png",
                               np.array(shots["platform_quat"]))
        paths += [path] if path is not None else []
    filmed = [r for r in records if "video" in r]
    if filmed:
        fell = [r for r in filmed if r["without"]["fall_time"] is not None]
        path = video_from_record("ch6-surfboard", (fell or filmed)[0]["video"],
                                 {"without": "without control", "with": "with control"},
                                 out_dir / "ch6_surfboard.gif")
        paths += [path] if path is not None else []
    return paths
