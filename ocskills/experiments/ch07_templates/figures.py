"""Figures of ``ch7-swingup1``: learning curves (Fig. 7.2), torques and templates (7.1), sweeps.

They read the trial records written by
:func:`~ocskills.experiments.ch07_templates.swingup1.run_trial` (``record["runs"][method]``
with ``returns``, ``episodes``, ``torques``, ``templates``; ``record["dt"]``;
``record["sweeps"]``); torques are those of the first trial's final greedy policies.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure


def torque_figure(records: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Greedy torques of each method over time; MT runs shaded by template, names on top."""
    runs = records[0]["runs"]
    dt = float(records[0]["dt"])
    fig = new_figure(figsize=(6.0 * len(runs), 3.8))
    for i, (method, run) in enumerate(runs.items()):
        ax = fig.add_subplot(1, len(runs), i + 1)
        u = np.asarray(run["torques"], dtype=np.float64)
        if u.ndim == 1:
            ax.plot(np.arange(u.shape[0]) * dt, u, color="k", lw=1.2)
        else:  # one line per joint
            for j, color in zip(range(u.shape[1]), ("k", "C3", "C4"), strict=False):
                ax.plot(np.arange(u.shape[0]) * dt, u[:, j], color=color, lw=1.2,
                        label=f"u{j + 1}")
            ax.legend(fontsize=7, loc="lower right")
        for j, seg in enumerate(run["templates"]):
            start, length = float(seg["start_s"]), float(seg["duration_s"])
            ax.axvspan(start, start + length, color=f"C{j % 10}", alpha=0.15)
            ax.text(start + 0.5 * length, 0.92, seg["template"], ha="center", fontsize=7,
                    transform=ax.get_xaxis_transform())
        ax.set_xlim(0.0, max(u.shape[0] * dt, dt))
        ax.set_title(f"{method}: return {run['returns'][-1]:.1f}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("torque [Nm]")
    fig.suptitle(title)
    return save_figure(fig, path)


def curves_figure(records: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Mean greedy return (and the range over trials) against the episodes collected."""
    fig = new_figure(figsize=(6.5, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for i, method in enumerate(records[0]["runs"]):
        curves = np.array([r["runs"][method]["returns"] for r in records], dtype=np.float64)
        x = np.asarray(records[0]["runs"][method]["episodes"], dtype=np.float64)
        ax.plot(x, curves.mean(axis=0), color=f"C{i}", label=method)
        ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=f"C{i}", alpha=0.2)
    ax.set_xlabel("episodes")
    ax.set_ylabel("greedy return")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    return save_figure(fig, path)


def sweep_figure(records: Sequence[Mapping[str, Any]], path: Path) -> Path | None:
    """Fig. 7.3: learning curves for each ``lambda`` (a) and each ``n_min`` (b)."""
    sweeps = records[0].get("sweeps") or {}
    if not any(sweeps.values()):
        return None
    fig = new_figure(figsize=(11.0, 4.0))
    for k, (name, label) in enumerate((("lambda", "lambda"), ("n_min", "n_min"))):
        ax = fig.add_subplot(1, 2, k + 1)
        for i, key in enumerate(sweeps.get(name, {})):
            curves = np.array([r["sweeps"][name][key]["returns"] for r in records])
            x = records[0]["sweeps"][name][key]["episodes"]
            ax.plot(x, curves.mean(axis=0), color=f"C{i}", label=f"{label} = {key}")
        ax.set_xlabel("episodes")
        ax.set_ylabel("greedy return")
        ax.legend(fontsize=7)
    fig.suptitle("ch7-swingup1: influence of lambda (a) and n_min (b), Fig. 7.3")
    return save_figure(fig, path)


def balance_figure(records: Sequence[Mapping[str, Any]], method: str, forces: Sequence[float],
                   path: Path) -> Path:
    """Fig. 7.6: the final greedy torques and the hip angle for every push, templates shaded."""
    final = records[0]["runs"][method]["final"]
    dt = float(records[0]["dt"])
    fig = new_figure(figsize=(3.6 * len(final), 5.6))
    for i, (force, ep) in enumerate(zip(forces, final, strict=True)):
        u = np.asarray(ep["torques"], dtype=np.float64)
        x = np.asarray(ep["states"], dtype=np.float64)
        top = fig.add_subplot(2, len(final), i + 1)
        top.plot(np.arange(u.shape[0]) * dt, u[:, 0], color="C0", label="ankle")
        top.plot(np.arange(u.shape[0]) * dt, u[:, 1], color="C1", label="hip")
        for j, seg in enumerate(ep["templates"]):
            start, length = float(seg["start_s"]), float(seg["duration_s"])
            top.axvspan(start, start + length, color=f"C{j + 2}", alpha=0.15)
            top.text(start + 0.5 * length, 0.92, seg["template"], ha="center", fontsize=7,
                     transform=top.get_xaxis_transform())
        top.set_title(f"F = {force:g} Ns: return {ep['return']:.1f}", fontsize=9)
        top.set_ylabel("torque [Nm]")
        top.legend(fontsize=7)
        bottom = fig.add_subplot(2, len(final), len(final) + i + 1)
        t = np.arange(x.shape[0]) * dt
        bottom.plot(t, x[:, 0], color="C0", label="ankle")
        bottom.plot(t, x[:, 1], color="C1", label="hip")
        bottom.set_xlabel("time [s]")
        bottom.set_ylabel("angle [rad]")
    fig.suptitle(f"ch7-balance2 ({method}): learned balancing per push (Fig. 7.6)")
    return save_figure(fig, path)
