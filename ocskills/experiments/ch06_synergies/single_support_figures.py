"""Figures of ``ch6-single-support`` (thesis Figs. 6.12(b), 6.13, 6.14)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.ch06_synergies.snapshots import snapshot_figure
from ocskills.experiments.ch06_synergies.video import video_from_record
from ocskills.experiments.framework.figures import new_figure, save_figure

#: Run label and line style of each mode.
STYLES = {"ds": ("DS-KS", "b-"), "ss": ("SS-KS", "g-"), "none": ("without control", "r--")}


def single_support_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                           out_dir: Path) -> list[Path]:
    """``ch6_single_support.png`` (Fig. 6.14), ``ch6_kick.png`` (Fig. 6.12(b)), snapshots, video.

    ``ch6_single_support_snapshots.png`` (Fig. 6.13) and ``ch6_single_support.gif`` (if the
    record has the video's states) are skipped where no OpenGL context can be made.
    """
    rec = records[0]
    fig = new_figure(figsize=(11, 6.5))
    labels = ("x (forward)", "y (sideways; the thesis' z)")
    for col in range(2):
        top = fig.add_subplot(2, 2, col + 1)
        bottom = fig.add_subplot(2, 2, col + 3)
        for mode, (label, style) in STYLES.items():
            run = rec[mode]
            t = np.array(run["t"])
            if mode != "none":
                top.plot(t, np.array(run["s"]).reshape(-1, 2)[:, col], style, label=label)
            bottom.plot(t, np.array(run["error"]).reshape(-1, 2)[:, col] * 100, style,
                        label=label)
            if run["fall_time"] is not None:
                bottom.axvspan(run["fall_time"], t[-1] if t.size else run["fall_time"],
                               color="r", alpha=0.1)
        top.set_title(labels[col])
        top.set_ylabel("s")
        bottom.set_ylabel("error e [cm]")
        bottom.set_xlabel("t [s]")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    paths = [save_figure(fig, out_dir / "ch6_single_support.png")]
    kick = rec["kick"]
    fig = new_figure(figsize=(7, 3.5))
    ax = fig.add_subplot(1, 1, 1)
    angles = np.array(kick["angles"]).reshape(len(kick["t"]), -1)
    for j, name in enumerate(kick["joints"]):
        ax.plot(kick["t"], angles[:, j], label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("joint angle [rad]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, out_dir / "ch6_kick.png"))
    shots = rec["snapshots"]
    if shots["t"]:
        path = snapshot_figure("ch6-single-support", np.array(shots["qpos"]), shots["t"],
                               "SS-KS", out_dir / "ch6_single_support_snapshots.png",
                               size=(2.6, 3.0), fontsize=9)
        paths += [path] if path is not None else []
    if "video" in rec:
        path = video_from_record("ch6-single-support", rec["video"],
                                 {mode: label for mode, (label, _) in STYLES.items()},
                                 out_dir / "ch6_single_support.gif")
        paths += [path] if path is not None else []
    return paths
