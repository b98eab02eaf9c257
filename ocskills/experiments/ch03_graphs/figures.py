"""Figures of chapter 3: graphs over the maps (Figs. 3.4, 3.6, 3.8a) and learning curves."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from ocskills.core.exceptions import UnknownNameError
from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.tasks import make_task
from ocskills.tasks.puddle_dynamic import DynamicPuddleWorld
from ocskills.tasks.puddle_static import StaticPuddleWorld
from ocskills.tasks.puddles import puddle_depth


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """The first trial's graph snapshots over the puddle depth, and all learning curves."""
    snaps = records[0]["asg"]["snapshots"]
    fig = new_figure(figsize=(4.0 * max(len(snaps), 1), 4.0))
    for k, snap in enumerate(snaps):
        ax = fig.add_subplot(1, max(len(snaps), 1), k + 1)
        draw_puddles(ax, "puddle-static")
        nodes = np.asarray(snap["nodes"])
        ax.plot(nodes[:, 0], nodes[:, 1], ".", color="k", ms=2)
        path = np.asarray(snap["path"])
        if snap["reaches_goal"]:
            ax.plot(path[:, 0], path[:, 1], "-", color="r", lw=1.5)
        ax.set_title(f"t = {snap['training_time']:.0f} s, {len(nodes)} nodes ({snap['phase']})",
                     fontsize=9)
    paths = [save_figure(fig, out_dir / "ch3_puddle_graph.png")]
    paths.append(asg_vs_ps_curves(records, "x{n}", out_dir / "ch3_puddle_curves.png"))
    return paths


def asg_vs_ps_curves(records: Sequence[Mapping[str, Any]], cells: str, path: Path) -> Path:
    """Learning curves of the graph learner and of PS per grid size ``n`` ("PS n" + ``cells``).

    ``cells`` may name ``{n}`` again, e.g. ``"x{n}"`` for ``n x n`` grids.
    """
    curves = {"ASG": [r["asg"]["returns"] for r in records]}
    curves.update({f"PS {n}" + cells.format(n=n): [r["ps"][n] for r in records]
                   for n in records[0]["ps"]})
    return learning_curves(records[0]["checkpoints"], curves, path)


def draw_puddles(ax: Axes, task_name: str) -> None:
    """The puddle cost rate of a puddle world's positions as filled contours on the unit square."""
    task = make_task(task_name)
    xs = np.linspace(0.0, 1.0, 101)
    grid = np.stack(np.meshgrid(xs, xs), axis=-1)
    if isinstance(task, StaticPuddleWorld):
        depth = task.puddle_cost_rate(grid)
    elif isinstance(task, DynamicPuddleWorld):
        depth = task.puddle_weight * puddle_depth(task.layout, grid)
    else:
        raise UnknownNameError("puddle world", task_name, ("puddle-static", "puddle-dynamic-2d"))
    ax.contourf(xs, xs, depth, levels=8, cmap="Blues")
    ax.set_aspect("equal")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)


def learning_curves(
    checkpoints: Sequence[float], curves: Mapping[str, Sequence[Sequence[float]]], path: Path,
) -> Path:
    """Mean greedy return over the trials per learner against training time, saved at ``path``."""
    fig = new_figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for k, (label, runs) in enumerate(curves.items()):
        ax.plot(checkpoints, np.mean(np.asarray(runs, dtype=float), axis=0),
                "o-" if k == 0 else "s--", label=label)
    ax.set_xlabel("training time [s]")
    ax.set_ylabel("return of the greedy policy")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def reward_prediction_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Fig. 3.3: greedy return against the fraction of visited edges; the first trial's graph."""
    fig = new_figure(figsize=(10.0, 4.0))
    ax = fig.add_subplot(1, 2, 1)
    for name in ("with", "without"):
        for k, rec in enumerate(records):
            run = rec[name]
            ax.plot(run["fractions"], run["returns"], "-" if name == "with" else "--",
                    color="C0" if name == "with" else "C1",
                    label=f"{name} reward prediction" if k == 0 else None)
    ax.axhline(records[0]["with"]["optimum"], color="k", lw=0.8, label="optimum (trial 1)")
    ax.set_xlabel("fraction of edges visited")
    ax.set_ylabel("return of the greedy policy")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(1, 2, 2)
    draw_puddles(ax, "puddle-static")
    nodes = np.asarray(records[0]["with"]["nodes"])
    ax.plot(nodes[:, 0], nodes[:, 1], ".", color="k", ms=2)
    path = np.asarray(records[0]["with"]["path"])
    ax.plot(path[:, 0], path[:, 1], "-", color="r", lw=1.5)
    ax.set_title(f"{len(nodes)} nodes, greedy path with prediction", fontsize=9)
    return [save_figure(fig, out_dir / "ch3_reward_prediction.png")]


def arm3_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Fig. 3.6: the first trial's greedy arm trajectory and its nodes' tips; Fig. 3.7 curves."""
    obstacles = records[0].get("obstacles")
    task = make_task("arm3-reach", **({} if obstacles is None else
                                      {"obstacles": tuple(tuple(b) for b in obstacles)}))
    fig = new_figure(figsize=(5.0, 5.0))
    ax = fig.add_subplot(1, 1, 1)
    for x0, x1, z0, z1 in task.obstacles:
        ax.fill([x0, x1, x1, x0], [z0, z0, z1, z1], color="0.6")
    ax.add_patch(Circle(task.goal, task.goal_radius, color="r", alpha=0.4))
    nodes = np.asarray(records[0]["asg"].get("node_states", []), dtype=float).reshape(-1, 3)
    if nodes.size:  # where the graph's nodes put the tip
        tip_nodes = np.array([task.tip(q) for q in nodes])
        ax.plot(tip_nodes[:, 0], tip_nodes[:, 1], ".", color="C2", ms=2, label="node tips")
        ax.legend(fontsize=8, loc="lower right")
    traj = np.asarray(records[0]["asg"]["trajectory"])
    for q in traj[:: max(1, len(traj) // 12)].tolist() + traj[-1:].tolist():
        pts = task.joint_points(np.asarray(q))
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="C0", ms=2, lw=1, alpha=0.6)
    tips = np.array([task.tip(q) for q in traj])
    ax.plot(tips[:, 0], tips[:, 1], "-", color="k", lw=1)
    ax.set_title(f"greedy trajectory ({records[0]['asg']['nodes']} nodes)", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 1.5)
    ax.set_ylim(-0.2, 1.6)
    paths = [save_figure(fig, out_dir / "ch3_arm3_trajectory.png")]
    paths.append(asg_vs_ps_curves(records, "^3", out_dir / "ch3_arm3_curves.png"))
    return paths


def dynamic_puddle_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Fig. 3.8: the first trial's nodes and greedy trajectory (positions); learning curves."""
    fig = new_figure(figsize=(4.5, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    draw_puddles(ax, "puddle-dynamic-2d")
    nodes = np.asarray(records[0]["nodes"])
    ax.plot(nodes[:, 0], nodes[:, 1], ".", color="k", ms=2)
    traj = np.asarray(records[0]["trajectory"])
    ax.plot(traj[:, 0], traj[:, 1], "-", color="r", lw=1.5)
    ax.plot([0.9, 1.0], [1.0, 0.9], "-", color="g")
    ax.set_title(f"{len(nodes)} nodes, greedy trajectory", fontsize=9)
    paths = [save_figure(fig, out_dir / "ch3_dynamic_puddle_graph.png")]
    curves = {m.upper(): [r["curves"][m] for r in records] for m in records[0]["curves"]}
    paths.append(learning_curves(records[0]["checkpoints"], curves,
                                 out_dir / "ch3_dynamic_puddle_curves.png"))
    return paths
