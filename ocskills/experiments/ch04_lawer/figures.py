r"""The ch. 4 figures: greedy learning curves with 95 % intervals and greedy action trajectories.

Both read the trial records of the ch. 4 experiments (``record["runs"][method]`` as written by
:func:`~ocskills.experiments.ch04_lawer.learners.learning_run`, ``record["dt"]`` the control
step [s]); the actions drawn are those of the first trial's final greedy policy from the fixed
start.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes

from ocskills.experiments.ch04_lawer.learners import confidence_interval
from ocskills.experiments.framework.figures import new_figure, save_figure


def plot_learning_curves(ax: Axes, records: Sequence[Mapping[str, Any]]) -> None:
    """Mean greedy return per cycle and its 95 % interval over the trials, one line per method."""
    for i, m in enumerate(records[0]["runs"]):
        curves = np.array([r["runs"][m]["returns"] for r in records], dtype=np.float64)
        ci = [confidence_interval(curves[:, c].tolist()) for c in range(curves.shape[1])]
        x = np.arange(1, curves.shape[1] + 1)
        ax.errorbar(x, curves.mean(axis=0), yerr=ci, color=f"C{i}", capsize=2, label=m)
    ax.set_xlabel("data-collection / FQI cycle")
    ax.set_ylabel("greedy return from the start")
    ax.legend(fontsize=8)


def plot_actions(
    ax: Axes, actions: Any, dt: float, label: str, color: str | None = None
) -> None:
    """Each action dimension of ``actions`` (T, n_a) over time [s] (``label``, ``label[i]``)."""
    a = np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)
    t = np.arange(a.shape[0]) * dt
    for i in range(a.shape[1]):
        name = label if a.shape[1] == 1 else f"{label}[{i}]"
        ax.plot(t, a[:, i], color=color if color is not None else f"C{i}", label=name)
    ax.set_xlabel("time [s]")


def curves_and_actions(
    records: Sequence[Mapping[str, Any]],
    path: Path,
    title: str,
    action_label: str,
    per_method: bool,
) -> Path:
    """Learning curves beside the greedy actions and save the PNG at ``path``.

    Parameters
    ----------
    records : sequence of mapping
        Trial records (module docstring).
    path : Path
        Where the PNG goes.
    title : str
        Figure title.
    action_label : str
        Axis label of the actions, with its unit (e.g. ``"torque [Nm]"``).
    per_method : bool
        One action panel per method, a line per action dimension (Fig. 4.3c/d), instead of all
        methods in one panel (Fig. 4.1c/d, one-dimensional actions).
    """
    methods = list(records[0]["runs"])
    n_panels = 1 + (len(methods) if per_method else 1)
    fig = new_figure(figsize=(5.5 * n_panels, 4))
    plot_learning_curves(fig.add_subplot(1, n_panels, 1), records)
    dt = float(records[0]["dt"])
    shared = None if per_method else fig.add_subplot(1, n_panels, 2)
    for i, m in enumerate(methods):
        ax = fig.add_subplot(1, n_panels, 2 + i) if shared is None else shared
        actions = records[0]["runs"][m]["actions"]
        plot_actions(ax, actions, dt, m, None if per_method else f"C{i}")
        ax.set_ylabel(action_label)
        if per_method:
            ax.set_title(m)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    return save_figure(fig, path)
