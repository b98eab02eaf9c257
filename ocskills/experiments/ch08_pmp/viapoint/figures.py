"""Figures of ``ch8-viapoint`` in the layout of the thesis' Figs. 8.3, 8.4 and 8.5."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure

_LABELS = {"pmp_cma": "PMP (CMA)", "dmp_cma": "DMP (CMA)", "dmp_pi2": "DMP (PI2)"}
_TARGETS = (1.5, 1.25, 1.0, 0.75, 0.5)


def reading_label(rec: Mapping[str, Any]) -> str:
    """The DMP reading for the titles, e.g. ``", time-spaced centers"``."""
    reading = rec.get("dmp_reading", {})
    label = f", {reading.get('dmp_spacing', 'phase')}-spaced centers"
    if reading.get("dmp_feedforward", False):
        label += ", feed-forward"
    return label


def _fig_8_3(rec: Mapping[str, Any], out_dir: Path) -> Path:
    fig = new_figure(figsize=(10, 6.5))
    dt, v = float(rec["dt"]), int(rec["via_index"])
    for row, (key, title) in enumerate((("optimal_pmp", "PMP (optimal)"),
                                        ("best_dmp", "DMP (best available)"))):
        data = rec[key]
        phi = np.asarray(data["phi"])
        t = np.arange(np.asarray(data["phi_std"]).size) * dt
        ax = fig.add_subplot(2, 2, 2 * row + 1)
        for p in phi:
            ax.plot(t, p, color="C0" if row == 0 else "C1", lw=0.5, alpha=0.5)
        ax.plot([v * dt], [-0.2], "kx", ms=9, mew=2)
        ax.plot([t[-1]], [1.0], "ko", ms=6)
        ax.set_title(f"{title}: {len(phi)} roll-outs, cost {data['cost_mean']:.0f} "
                     f"+- {data['cost_std']:.0f}", fontsize=9)
        ax.set_ylabel("phi")
        ax2 = fig.add_subplot(2, 2, 2 * row + 2)
        ax2.plot(t, np.asarray(data["phi_std"]) ** 2, color="C0" if row == 0 else "C1")
        ax2.axvline(v * dt, color="k", ls=":", lw=0.8)
        ax2.set_ylabel("variance of phi")
        ax2.set_title("trial-to-trial variance", fontsize=9)
        if row == 1:
            ax.set_xlabel("time [s]")
            ax2.set_xlabel("time [s]")
    fig.suptitle("Fig. 8.3: best available policies, via-point task (sigma = 20"
                 f"{reading_label(rec)})")
    return save_figure(fig, out_dir / "fig8_3_best_policies.png")


def _fig_8_4(records: Sequence[Mapping[str, Any]], out_dir: Path) -> Path:
    fig = new_figure(figsize=(11, 4.5))
    optimum = float(np.mean([r["optimal_pmp"]["expected"] for r in records]))
    optimum_free = float(np.mean([r["optimal_pmp"]["noise_free"] for r in records]))
    for col, (tag, title) in enumerate((("nonoise", "(a) no noise"),
                                        ("noise", "(b) noise sigma = 20"))):
        ax = fig.add_subplot(1, 2, col + 1)
        for i, name in enumerate(("pmp_cma", "dmp_cma", "dmp_pi2")):
            curves = [r[f"curves_{tag}"][name] for r in records]
            n = min(len(c["episodes"]) for c in curves)
            if n == 0:
                continue
            ep = np.asarray(curves[0]["episodes"][:n], dtype=float)
            vals = np.array([c["cost"][:n] for c in curves], dtype=float)
            mu, sd = vals.mean(axis=0), vals.std(axis=0)
            ax.plot(ep, mu, color=f"C{i}", label=_LABELS[name])
            ax.fill_between(ep, np.maximum(mu - sd, 1.0), mu + sd, color=f"C{i}", alpha=0.2)
        ax.axhline(optimum if tag == "noise" else optimum_free, color="k", ls="--", lw=0.8,
                   label="optimum")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("episodes")
        ax.set_ylabel("best cost so far" if tag == "nonoise"
                      else "expected cost of the search mean")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.suptitle(f"Fig. 8.4: learning curves, mean +- std over {len(records)} trials"
                 f"{reading_label(records[0])}")
    return save_figure(fig, out_dir / "fig8_4_learning_curves.png")


def _fig_8_5(rec: Mapping[str, Any], out_dir: Path) -> Path:
    fig = new_figure(figsize=(13, 4))
    dt, v = float(rec["dt"]), int(rec["via_index"])
    gen = rec["generalisation"]
    g1, d1 = float(rec["learned_via_point_pmp"]), float(rec["learned_via_time_pmp"])
    for col, (key, title) in enumerate((("dmp", "(a) DMPs with varying goals"),
                                        ("pmp", "(b) PMPs with varying goals"),
                                        ("pmp_adapted", "(c) PMPs, adapted via-points"))):
        ax = fig.add_subplot(1, 3, col + 1)
        for i, (x, target) in enumerate(zip(gen[key], _TARGETS, strict=True)):
            t = np.arange(len(x)) * dt
            ax.plot(t, x, color=f"C{i}", label=f"g_T = {target:g}")
            ax.plot([t[-1]], [target], "o", color=f"C{i}", ms=4)
            if key == "pmp_adapted":
                ax.plot([d1], [g1 + target - 1.0], "x", color=f"C{i}", ms=7)
        if key != "pmp_adapted":
            ax.plot([v * dt], [-0.2], "kx", ms=9, mew=2)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("time [s]")
        if col == 0:
            ax.set_ylabel("phi (mean trajectory)")
            ax.legend(fontsize=7)
    fig.suptitle("Fig. 8.5: generalization to new targets (policies learned with noise)")
    return save_figure(fig, out_dir / "fig8_5_generalisation.png")


def make_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                 out_dir: Path) -> list[Path]:
    """Figs. 8.3 and 8.5 from the first trial, Fig. 8.4 over all trials."""
    return [_fig_8_3(records[0], out_dir), _fig_8_4(records, out_dir),
            _fig_8_5(records[0], out_dir)]
