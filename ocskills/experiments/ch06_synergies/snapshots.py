"""Rendered snapshots of the HOAP-2 for the ch. 6 figures (Figs. 6.11, 6.13)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ocskills.core.exceptions import RenderError
from ocskills.core.shapes import FloatArray
from ocskills.experiments.framework.figures import new_figure, save_figure
from ocskills.sim.tree_render import render_tree_offscreen


def snapshot_figure(experiment: str, qpos: FloatArray, times: Sequence[float], label: str,
                    path: Path, platform_quat: FloatArray | None = None, *,
                    size: tuple[float, float] = (3.0, 3.3),
                    fontsize: float | None = None) -> Path | None:
    """A row of off-screen renderings of ``qpos`` (k, nq), titled ``t = ... s (label)``.

    ``size`` is the width and height [in] of one picture; ``None`` (and a note printed for
    ``experiment``) where no OpenGL context can be made.
    """
    try:
        frames = render_tree_offscreen("hoap2", np.asarray(qpos), platform_quat)
    except RenderError as exc:  # no OpenGL here: the plots only
        print(f"{experiment}: no snapshots rendered ({exc})")
        return None
    fig = new_figure(figsize=(size[0] * len(frames), size[1]))
    for i, (frame, t) in enumerate(zip(frames, times, strict=True)):
        ax = fig.add_subplot(1, len(frames), i + 1)
        ax.imshow(frame)
        ax.set_title(f"t = {t:.1f} s ({label})", fontsize=fontsize)
        ax.axis("off")
    return save_figure(fig, path)
