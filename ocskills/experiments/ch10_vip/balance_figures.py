"""Figures of the ch. 10 balancing experiments: learning curves and the learned strategies."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import FuncFormatter, MaxNLocator

from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.movement.templates import M1Params, M2Params, m1_desired, m2_desired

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
        # labelled ticks at round values (the curves often span less than one decade, where
        # the decade ticks of symlog leave the axis unlabelled)
        ax.yaxis.set_major_locator(MaxNLocator(6))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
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


def velocity_profiles(path: Path) -> Path:
    """Fig. 10.7: desired velocities (top) and positions (bottom) of m1 and m2, one joint.

    m1 from rest at 0 to ``p_1 = 0.5`` rad (``d_1 = 0.4``, ``d_2 = 0.6`` s), m2 from rest at
    0.5 rad to upright (``d_1 = 0.3`` s), for three slopes ``c_1 = c_2`` (m1) or ``c_1`` with the
    decay rates ``c_2`` (m2).
    """
    t = np.linspace(0.0, 2.0, 401)[:, None]
    one = np.ones(1)
    fig = new_figure(figsize=(9.0, 5.5))
    axes = [[fig.add_subplot(2, 2, 1 + r * 2 + c) for c in range(2)] for r in range(2)]
    for i, c in enumerate((0.3, 0.8, 1.5)):
        m1 = M1Params(0.5 * one, c * one, c * one, one, one, 0.4 * one, 0.6 * one)
        q1, v1 = m1_desired(t, 0.0 * one, 0.0 * one, m1)
        m2 = M2Params(c * one, (2.0 + 2.0 * i) * one, one, one, 0.3 * one)
        q2, v2 = m2_desired(t, 0.5 * one, 0.0 * one, 0.0 * one, m2)
        for col, (q, v, label) in enumerate(((q1, v1, f"c1 = c2 = {c}"),
                                             (q2, v2, f"c1 = {c}, c2 = {2 + 2 * i} 1/s"))):
            axes[0][col].plot(t[:, 0], v[:, 0], color=f"C{i}", label=label)
            axes[1][col].plot(t[:, 0], q[:, 0], color=f"C{i}")
    for col, name in enumerate(("m1", "m2")):
        axes[0][col].set_title(f"template {name}", fontsize=9)
        axes[0][col].set_ylabel("desired velocity [rad/s]")
        axes[1][col].set_ylabel("desired position [rad]")
        axes[1][col].set_xlabel("time [s]")
        axes[0][col].legend(fontsize=7)
    return save_figure(fig, path)
