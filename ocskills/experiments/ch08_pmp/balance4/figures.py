"""Figures of ``ch8-balance4`` in the style of the thesis' Figs. 8.7-8.11."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.experiments.framework.figures import new_figure, save_figure

JOINTS = ("ankle", "knee", "hip", "arm")
COLOURS = ("C0", "C1", "C2", "C3")


def _arr(x: ArrayLike) -> np.ndarray:
    return np.array(x, dtype=float)  # None -> nan


def _best(records: Sequence[Mapping[str, Any]], key: str) -> Mapping[str, Any]:
    return min(records, key=lambda r: float(r["metrics"][key]))


def best_policy_figure(records: Sequence[Mapping[str, Any]], out_dir: Path) -> Path:
    """Figs. 8.7, 8.8: roll-outs of the best DMP and PMP (angles, variance, controls)."""
    fig = new_figure(figsize=(14, 7.5), layout="constrained")
    for row, (name, key) in enumerate((("DMP", "dmp"), ("PMP", "pmp"))):
        rec = _best(records, f"{key}_cost")
        ev = rec["eval"][key]
        t, q, u, var = _arr(ev["t"]), _arr(ev["q"]), _arr(ev["u"]), _arr(ev["q_var"])
        axes = [fig.add_subplot(2, 3, 3 * row + k + 1) for k in range(3)]
        for j in range(4):
            for i in range(q.shape[0]):
                axes[0].plot(t, q[i, :, j], color=COLOURS[j], lw=0.5, alpha=0.4,
                             label=JOINTS[j] if i == 0 else None)
                axes[2].plot(t[: u.shape[1]], u[i, :, j], color=COLOURS[j], lw=0.5, alpha=0.4,
                             label=JOINTS[j] if i == 0 else None)
            axes[1].plot(t, var[:, j], color=COLOURS[j], label=JOINTS[j])
        if key == "pmp":
            d1, g1 = float(rec["via_point"]["d1"]), np.asarray(rec["via_point"]["g1"])
            axes[0].scatter([d1] * 4, g1, marker="x", s=80, c=list(COLOURS), zorder=5)
            i1 = int(np.argmin(np.abs(t - d1)))
            axes[1].scatter([d1] * 4, var[i1], marker="x", s=80, c=list(COLOURS), zorder=5)
        cost = float(rec["metrics"][f"{key}_cost"])
        ok = float(rec["metrics"][f"{key}_success_rate"])
        axes[0].set_title(f"{name}: angles ({q.shape[0]} of {len(ev['costs'])} roll-outs)",
                          fontsize=9)
        axes[1].set_title(f"{name}: variance (cost {cost:.0f}, {ok:.0%} standing)", fontsize=9)
        axes[2].set_title(f"{name}: noisy controls", fontsize=9)
        axes[0].set_ylabel("angle [rad]")
        axes[1].set_ylabel("variance [rad^2]")
        axes[2].set_ylabel("torque [Nm]")
        for ax in axes:
            ax.set_xlabel("time [s]")
            ax.legend(fontsize=7)
    return save_figure(fig, out_dir / "fig8_7_8_best_policies.png")


def _curve_band(records: Sequence[Mapping[str, Any]], key: str) -> tuple[np.ndarray, ...]:
    curves = [r["curves"][key] for r in records]
    n = min(len(c["cost"]) for c in curves)
    ep = _arr(curves[0]["episodes"][:n])
    costs = np.array([c["cost"][:n] for c in curves], dtype=float)
    return ep, costs.mean(axis=0), costs.std(axis=0)


def learning_curve_figure(records: Sequence[Mapping[str, Any]], out_dir: Path,
                          keys: Sequence[tuple[str, str]], name: str, title: str) -> Path:
    """Figs. 8.9 / 8.11: mean +- std over trials of the per-iteration mean cost."""
    fig = new_figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for key, label in keys:
        ep, m, s = _curve_band(records, key)
        ax.plot(ep, m, label=label)
        ax.fill_between(ep, np.maximum(m - s, 1.0), m + s, alpha=0.2)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("episodes")
    ax.set_ylabel("cost eq. (8.6)")
    ax.set_title(f"{title} ({len(records)} trial(s), mean +- std)")
    ax.legend()
    return save_figure(fig, out_dir / name)


def generalization_figure(records: Sequence[Mapping[str, Any]], out_dir: Path) -> Path:
    """Fig. 8.10: joint angles for the final arm targets, dots where the robot fell."""
    fig = new_figure(figsize=(14, 6.5), layout="constrained")
    for row, (name, key) in enumerate((("DMP", "dmp"), ("PMP", "pmp"))):
        gen = _best(records, f"{key}_cost")["generalisation"][key]
        targets = gen["targets"]
        cmap = [f"C{i % 10}" for i in range(len(targets))]
        for j in range(4):
            ax = fig.add_subplot(2, 4, 4 * row + j + 1)
            for i, a in enumerate(targets):
                t, q = _arr(gen["t"][i]), _arr(gen["q"][i])
                ax.plot(t, q[:, j], color=cmap[i], lw=1, label=f"{a:g}")
                if not gen["success"][i]:
                    ax.plot(t[-1], q[-1, j], "o", color=cmap[i], ms=7)
            ax.set_title(f"{name}: {JOINTS[j]} ({sum(gen['success'])}/{len(targets)} ok)")
            ax.set_xlabel("time [s]")
            if j == 0:
                ax.set_ylabel("angle [rad]")
            if row == 0 and j == 3:
                ax.legend(fontsize=6, title="arm target", title_fontsize=6)
    return save_figure(fig, out_dir / "fig8_10_generalisation.png")


def push_sweep_figure(records: Sequence[Mapping[str, Any]], out_dir: Path) -> Path:
    """Diagnosis: PMP-CMA's final success rate and cost vs the push ``F`` (trial 0)."""
    every = list(records[0].get("push_sweep", []))
    own = str(records[0].get("push_model", "table"))
    rows = [r for r in every if r["push_model"] == own]
    extra = [r for r in every if r["push_model"] != own]
    main = records[0]["metrics"]
    pushes = [float(r["push"]) for r in rows] + [float(records[0].get("push", 25.0))]
    success = [float(r["success_rate"]) for r in rows] + [float(main["pmp_success_rate"])]
    cost = [float(r["cost"]) for r in rows] + [float(main["pmp_cost"])]
    fig = new_figure(figsize=(9, 3.8), layout="constrained")
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ax1.plot(pushes, success, "o-")
    ax1.set_xlabel("push F [N s]")
    ax1.set_ylabel("roll-outs standing 5 s")
    ax1.set_ylim(-0.05, 1.05)
    ax2.semilogy(pushes, cost, "o-")
    for r in extra:
        label = f"{r['push_model']} push"
        ax1.plot([r["push"]], [r["success_rate"]], "s", color="C3", label=label)
        ax2.plot([r["push"]], [r["cost"]], "s", color="C3", label=label)
    if extra:
        ax1.legend(fontsize=7)
    ax2.set_xlabel("push F [N s]")
    ax2.set_ylabel("final PMP cost eq. (8.6)")
    ax1.set_title(f"PMP-CMA at smaller pushes ({own} push, trial 0)", fontsize=9)
    return save_figure(fig, out_dir / "push_sweep_diagnosis.png")


def make_figures(records: Sequence[Mapping[str, Any]], metrics: Mapping[str, float],
                 out_dir: Path) -> list[Path]:
    """All figures of the experiment."""
    return [
        best_policy_figure(records, out_dir),
        learning_curve_figure(records, out_dir, [("pmp", "PMP-CMA"), ("dmp", "DMP-CMA"),
                                                 ("pi2", "DMP-PI2")],
                              "fig8_9_learning_curves.png", "Balancing: learning curves"),
        generalization_figure(records, out_dir),
        learning_curve_figure(records, out_dir, [("pmp", "PMP (known model)"),
                                                 ("pmp_learned", "PMP (learned LWR model)"),
                                                 ("dmp", "DMP-CMA")],
                              "fig8_11_model_learning.png", "Balancing: model learning"),
        push_sweep_figure(records, out_dir),
    ]
