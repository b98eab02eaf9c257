"""Figures of ``ch3-puddle``: the graph over the puddle map (Fig. 3.4), learning curves (3.5)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.tasks import make_task


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """The first trial's graph snapshots over the puddle depth, and all learning curves."""
    task = make_task("puddle-static")
    xs = np.linspace(0.0, 1.0, 101)
    grid = np.stack(np.meshgrid(xs, xs), axis=-1)
    depth = task.puddle_cost_rate(grid)
    snaps = records[0]["asg"]["snapshots"]
    fig = new_figure(figsize=(4.0 * max(len(snaps), 1), 4.0))
    for k, snap in enumerate(snaps):
        ax = fig.add_subplot(1, max(len(snaps), 1), k + 1)
        ax.contourf(xs, xs, depth, levels=8, cmap="Blues")
        nodes = np.asarray(snap["nodes"])
        ax.plot(nodes[:, 0], nodes[:, 1], ".", color="k", ms=2)
        path = np.asarray(snap["path"])
        if snap["reaches_goal"]:
            ax.plot(path[:, 0], path[:, 1], "-", color="r", lw=1.5)
        ax.set_title(f"t = {snap['training_time']:.0f} s, {len(nodes)} nodes ({snap['phase']})",
                     fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
    paths = [save_figure(fig, out_dir / "ch3_puddle_graph.png")]
    fig = new_figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    t = np.asarray(records[0]["checkpoints"])
    ax.plot(t, np.mean([r["asg"]["returns"] for r in records], axis=0), "o-", label="ASG")
    for n in records[0]["ps"]:
        ax.plot(t, np.mean([r["ps"][n] for r in records], axis=0), "s--", label=f"PS {n}x{n}")
    ax.set_xlabel("training time [s]")
    ax.set_ylabel("return of the greedy policy")
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, out_dir / "ch3_puddle_curves.png"))
    return paths
