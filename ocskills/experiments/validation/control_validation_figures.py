"""Figures of ``control-validation``: trajectories, torques with limits, model vs MuJoCo."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_STYLE = {"ilqg": "C0", "aico": "C3"}


def _plot_run(ax_q: Axes, ax_u: Axes, trace: Mapping[str, Any], planner: str) -> None:
    xm = np.asarray(trace["model_states"])
    xj = np.asarray(trace["mujoco_states"])
    uj = np.asarray(trace["mujoco_controls"])
    t = np.arange(xm.shape[0]) * trace["dt"]
    n = len(trace["joints"])
    limit = np.asarray(trace["u_high"])
    for j in range(n):
        ls = ["-", ":", "-.", (0, (5, 1))][j % 4]
        ax_q.plot(t, xm[:, j], color=_STYLE[planner], ls=ls, lw=1.5,
                  label=f"{planner} {trace['joints'][j]} (model)")
        ax_q.plot(t, xj[:, j], color="k", ls="--", lw=0.7)
        ax_u.plot(t[:-1], uj[:, j] / limit[j], color=_STYLE[planner], ls=ls, lw=1.2,
                  label=f"{planner} {trace['joints'][j]}")


def make_figures(
    records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Swing-ups and the 4-link push: angles (model colored, MuJoCo black dashed), torques."""
    traces: Mapping[str, Any] = records[0]["traces"]
    problems = sorted({k.rsplit("_", 1)[0] for k in traces})
    fig = new_figure(figsize=(11, 3.2 * len(problems)))
    for row, name in enumerate(problems):
        ax_q = fig.add_subplot(len(problems), 2, 2 * row + 1)
        ax_u = fig.add_subplot(len(problems), 2, 2 * row + 2)
        for planner in ("ilqg", "aico"):
            key = f"{name}_{planner}"
            if key in traces:
                _plot_run(ax_q, ax_u, traces[key], planner)
        ax_q.set_title(f"{name}: joint angles (MuJoCo dashed black)", fontsize=9)
        ax_q.set_ylabel("angle [rad]")
        ax_u.set_title("torques / torque limit (MuJoCo)", fontsize=9)
        for bound in (-1.0, 1.0):
            ax_u.axhline(bound, color="k", lw=0.8, ls=":")
        ax_u.set_ylim(-1.15, 1.15)
        ax_q.legend(fontsize=6, ncol=2)
        if row == len(problems) - 1:
            ax_q.set_xlabel("time [s]")
            ax_u.set_xlabel("time [s]")
    fig.suptitle("control-validation: iLQG (blue) and AICO (red) plans executed in MuJoCo")
    paths = [save_figure(fig, out_dir / "control_validation_trajectories.png")]

    fig = new_figure(figsize=(6, 4))
    ax = fig.add_subplot(1, 1, 1)
    for key, trace in sorted(traces.items()):
        hist = np.asarray(trace["cost_history"], dtype=float)
        planner = key.rsplit("_", 1)[1]
        ax.semilogy(np.arange(hist.size), hist - hist.min() + 1e-12, color=_STYLE[planner],
                    label=key)
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost - final cost")
    ax.set_title("convergence of the planners")
    ax.legend(fontsize=6)
    paths.append(save_figure(fig, out_dir / "control_validation_convergence.png"))
    return paths
