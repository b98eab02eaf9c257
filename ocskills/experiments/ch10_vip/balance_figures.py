"""Figures of the ch. 10 balancing experiments: learning curves and the learned strategies."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure

#: Angle sample spacing of the stored strategies [s] (every 5th 10-ms step).
ANGLE_DT = 0.05


#: Joint names of the stored angles by the number of joints.
JOINT_NAMES = {2: ("ankle phi1", "hip phi2"), 4: ("ankle", "knee", "hip", "arm")}


def _band(ax: Any, records: Sequence[Mapping[str, Any]], method: str, key: str, i: int) -> None:
    """Median (line) and quartiles (band) over the trials of ``runs[method][key]``."""
    curves = np.array([r["runs"][method][key] for r in records], dtype=np.float64)
    x = np.asarray(records[0]["runs"][method]["episodes"])
    lo, med, hi = np.percentile(curves, [25, 50, 75], axis=0)
    ax.plot(x, med, color=f"C{i}", label=method)
    ax.fill_between(x, lo, hi, color=f"C{i}", alpha=0.2)


def learning_curves(
    records: Sequence[Mapping[str, Any]], groups: Sequence[Sequence[str]],
    titles: Sequence[str], path: Path, success: bool = False,
) -> Path:
    """One reward panel per group of methods (and the success rate of the first group)."""
    n = len(groups) + int(success)
    fig = new_figure(figsize=(5.5 * n, 4.0))
    for g, (methods, title) in enumerate(zip(groups, titles, strict=True)):
        ax = fig.add_subplot(1, n, g + 1)
        for i, method in enumerate(methods):
            _band(ax, records, method, records[0].get("curve_keys", {}).get(method, "reward"), i)
        ax.set_yscale("symlog", linthresh=100.0)
        ax.set_xlabel("episodes")
        ax.set_ylabel("reward -C")
        ax.set_title(f"{title}, median over {len(records)} trial(s)", fontsize=9)
        ax.legend(fontsize=8)
    if success:
        ax = fig.add_subplot(1, n, n)
        for i, method in enumerate(groups[0]):
            _band(ax, records, method, "success", i)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("episodes")
        ax.set_ylabel("fraction of the test pushes balanced")
    return save_figure(fig, path)


def strategies(checks: Sequence[tuple[str, Mapping[str, Any]]], path: Path) -> Path:
    """Joint angles [rad] over time of the final policies (one line per label)."""
    n_q = np.asarray(checks[0][1]["angles"]).shape[1]
    names = JOINT_NAMES.get(n_q, tuple(f"joint {j}" for j in range(n_q)))
    fig = new_figure(figsize=(4.5 * n_q, 3.5))
    axes = [fig.add_subplot(1, n_q, j + 1) for j in range(n_q)]
    for i, (label, check) in enumerate(checks):
        angles = np.asarray(check["angles"], dtype=np.float64)
        t = np.arange(angles.shape[0]) * ANGLE_DT
        for j, ax in enumerate(axes):
            ax.plot(t, angles[:, j], color=f"C{i % 10}",
                    label=f"{label} (R = {check['model_reward']:.4g})")
    for j, (ax, name) in enumerate(zip(axes, names, strict=True)):
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{name} [rad]")
        ax.set_xlim(0.0, 5.0)
        if j == 0:
            ax.legend(fontsize=7)
    return save_figure(fig, path)


def balance_figures(
    records: Sequence[Mapping[str, Any]], stem: str, groups: Sequence[Sequence[str]],
    titles: Sequence[str], out_dir: Path, checks: Sequence[tuple[str, Mapping[str, Any]]] = (),
    success: bool = False,
) -> list[Path]:
    """``<stem>.png`` (learning curves) and ``<stem>_strategies.png`` (first trial's policies).

    Without ``checks`` the strategies are each method's final policy of the first trial;
    ``success`` adds the success-rate panel of the first group.
    """
    out = Path(out_dir)
    shown = list(checks) or [(m, records[0]["runs"][m]["check"]) for grp in groups for m in grp]
    return [learning_curves(records, groups, titles, out / f"{stem}.png", success),
            strategies(shown, out / f"{stem}_strategies.png")]
