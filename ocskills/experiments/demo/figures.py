"""Figures of the ``demo``: push responses, the learning curve, a MuJoCo filmstrip."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.core.exceptions import RenderError
from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.sim.render import render_offscreen

#: Controllers and their titles, in the order of the columns.
TITLES = {"lqr": "LQR", "aico": "plain AICO", "pmp": "PMP learned with CMA-ES"}


def _status(run: Mapping[str, Any]) -> str:
    m = run["metrics"]
    return (f"cost {m['cost_mujoco']:.4g}, {m['success_rate']:.0%} of "
            f"{len(run['fallen'])} standing")


def response_figure(record: Mapping[str, Any], out_dir: Path) -> Path:
    """Joint angles and torque / limit of each controller's first MuJoCo episode."""
    runs = record["runs"]
    limits = np.asarray(record["limits"])
    fig = new_figure(figsize=(4.6 * len(TITLES), 6.5), layout="constrained")
    for col, (name, title) in enumerate(TITLES.items()):
        run = runs[name]
        t = np.asarray(run["t"], dtype=float)
        q = np.asarray(run["q"], dtype=float)  # None (after a fall) -> nan
        u = np.asarray(run["u"], dtype=float)
        ax_q = fig.add_subplot(2, len(TITLES), col + 1)
        ax_u = fig.add_subplot(2, len(TITLES), len(TITLES) + col + 1)
        for j, joint in enumerate(record["joints"]):
            ax_q.plot(t, q[:, j], color=f"C{j}", label=joint)
            ax_u.plot(t[: u.shape[0]], u[:, j] / limits[j], color=f"C{j}", lw=0.8)
        standing = np.flatnonzero(np.isfinite(q[:, 0]))
        t_end = float(t[standing[-1]]) if standing.size else 0.0
        if run["fallen"][0]:
            for ax in (ax_q, ax_u):
                ax.axvline(t_end, color="r", ls=":", lw=1.2)
            ax_q.text(t_end, 0.95, " falls", color="r", transform=ax_q.get_xaxis_transform(),
                      va="top", fontsize=8)
        for bound in (-1.0, 1.0):
            ax_u.axhline(bound, color="k", lw=0.8, ls="--")
        ax_q.set_title(f"{title}\n{_status(run)}", fontsize=9)
        ax_q.set_xlim(0.0, record["duration"])
        ax_u.set_xlim(0.0, record["duration"])
        ax_q.set_ylabel("joint angle [rad]")
        ax_u.set_ylabel("torque / torque limit")
        ax_u.set_xlabel("time [s]")
        if col == 0:
            ax_q.legend(fontsize=7)
    fig.suptitle(f"shoulder push {record['push']:g} N s, MuJoCo (first noisy episode)")
    return save_figure(fig, out_dir / "demo_push_response.png")


def learning_figure(record: Mapping[str, Any], out_dir: Path) -> Path:
    """CMA-ES learning curve of the PMP, the baselines' mean costs beside it."""
    curve = record["curve"]
    fig = new_figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    ax.semilogy(curve["episodes"], curve["cost"], "o-", ms=3, label="PMP: iteration mean")
    ax.semilogy(curve["episodes"], curve["best"], "-", color="C0", alpha=0.5,
                label="PMP: best so far")
    for k, name in enumerate(("lqr", "aico")):
        ax.axhline(record["runs"][name]["metrics"]["cost_model"], color=f"C{k + 1}", ls="--",
                   label=f"{TITLES[name]} (evaluated)")
    ax.axhline(record["runs"]["pmp"]["metrics"]["cost_model"], color="C0", ls=":",
               label="learned PMP (final, evaluated)")
    ax.set_xlabel("episodes")
    ax.set_ylabel("cost eq. (8.6)")
    ax.set_title("learning the PMP's via-point and precisions (CMA-ES)", fontsize=9)
    ax.legend(fontsize=7)
    return save_figure(fig, out_dir / "demo_learning_curve.png")


def filmstrip_figure(record: Mapping[str, Any], times: Sequence[float],
                     out_dir: Path) -> Path | None:
    """Frames of the learned PMP's first MuJoCo episode; ``None`` if rendering is unavailable."""
    run = record["runs"]["pmp"]
    t = np.asarray(run["t"], dtype=float)
    q = np.asarray(run["q"], dtype=float)
    steps = [int(np.argmin(np.abs(t - s))) for s in times]
    steps = [i for i in steps if np.all(np.isfinite(q[i]))]
    try:
        frames = render_offscreen("balancer4", q[steps])
    except RenderError as exc:
        print(f"demo: no filmstrip ({exc})")
        return None
    fig = new_figure(figsize=(1.6 * len(steps), 2.6), layout="constrained")
    for k, (i, img) in enumerate(zip(steps, frames, strict=True)):
        ax = fig.add_subplot(1, len(steps), k + 1)
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(f"{t[i]:.1f} s", fontsize=8)
    fig.suptitle("learned PMP recovering in MuJoCo", fontsize=9)
    return save_figure(fig, out_dir / "demo_filmstrip.png")


def make_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                 out_dir: Path) -> list[Path]:
    """The push-response and learning figures, and the filmstrip where rendering works."""
    record = records[0]
    paths = [response_figure(record, out_dir), learning_figure(record, out_dir)]
    strip = filmstrip_figure(record, record["filmstrip_times"], out_dir)
    return paths if strip is None else [*paths, strip]
