"""Figures of ``ch6-robustness`` (thesis Figs. 6.15, 6.16)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.experiments.framework.figures import new_figure, save_figure

#: Marker of the gain settings, in order (Fig. 6.15: red circles, blue crosses, green triangles).
MARKERS = ("ro", "bx", "g^", "ms", "cd")


def robustness_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                       out_dir: Path) -> list[Path]:
    """``ch6_robustness_lengths.png`` (Fig. 6.15) and ``ch6_robustness_gains.png`` (6.16)."""
    sweeps = [r for r in records if r["kind"] == "lengths"]
    fig = new_figure(figsize=(12, 4.5))
    ax = fig.add_subplot(1, 2, 1)
    traces = fig.add_subplot(1, 2, 2)
    for i, rec in enumerate(sweeps):
        marker = MARKERS[i % len(MARKERS)]
        label = f"K_P = {rec['kp']:g}, K_D = {rec['kd']:g}"
        ok = [(f, r["mse_x_cm2"]) for f, r in zip(rec["factors"], rec["runs"], strict=True)
              if r["stood"]]
        if ok:
            ax.semilogy(*zip(*ok, strict=True), marker, label=label)
        trace = next(r["trace"] for r in rec["runs"] if "trace" in r)
        cop = np.array(trace["cop"]).reshape(-1, 2) * 100
        traces.plot(cop[:, 1], cop[:, 0], marker[0] + "-", lw=0.8, label=label)
        ref = np.array(trace["reference"]).reshape(-1, 2) * 100
    if sweeps:
        traces.plot(ref[:, 1], ref[:, 0], "k-", lw=1.2, label="reference")
    ax.set_xlabel("length factor")
    ax.set_ylabel("mse of the CoP, x [cm^2] (robot stood)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    traces.set_xlabel("y (sideways) [cm]")
    traces.set_ylabel("x (forward) [cm]")
    traces.set_title("CoP at length factor 1")
    traces.set_aspect("equal")
    traces.grid(alpha=0.3)
    traces.legend(fontsize=7)
    paths = [save_figure(fig, out_dir / "ch6_robustness_lengths.png")]
    grid = [r for r in records if r["kind"] == "gains"]
    if grid:
        fig = new_figure(figsize=(6, 5))
        ax = fig.add_subplot(1, 1, 1)
        for rec in grid:
            for kd, ok in zip(rec["kd"], rec["stood"], strict=True):
                ax.loglog([rec["kp"]], [kd], "s", color="tab:green" if ok else "tab:red",
                          markersize=14)
        ax.set_xlabel("K_P [1/(m s)]")
        ax.set_ylabel("K_D [1/m]")
        ax.set_title("kick on the left foot, SS-KS: green stood, red fell")
        ax.grid(alpha=0.3, which="both")
        paths.append(save_figure(fig, out_dir / "ch6_robustness_gains.png"))
    return paths
