"""Animated GIFs of the HOAP-2 runs of ch. 6 (the surfboard and the kick), side by side.

A run is recorded at its control steps; :func:`video_states` samples it at the frame times
(holding the last state after a fall), :func:`write_video` renders every run off-screen
(:func:`~ocskills.sim.tree_render.render_tree_offscreen`), puts the runs side by side with a
caption (run label, time) and writes the GIF.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import RenderError, ShapeError
from ocskills.core.shapes import FloatArray
from ocskills.experiments.framework.animation import label_frames, save_gif
from ocskills.experiments.framework.schema import Flag, Number, Schema
from ocskills.movement.synergies.kinematic import BalanceRun
from ocskills.sim.tree_render import render_tree_offscreen

#: Width and height [px] of one run's picture.
PANEL = 240
#: Budget keys: whether to record and render the GIF, and its frames per second of run time.
VIDEO_SCHEMA: Schema = {"video": Flag(), "video_fps": Number(positive=True, maximum=50.0)}


def frame_times(duration: float, fps: float) -> FloatArray:
    """Frame times ``0, 1/fps, ...`` up to ``duration`` [s] (inclusive)."""
    return np.arange(int(np.floor(duration * fps + 1e-9)) + 1) / float(fps)


def video_states(t: ArrayLike, qpos: ArrayLike, times: ArrayLike) -> FloatArray:
    """The states (k, nq) of a run (``t`` (T,) [s], ``qpos`` (T, nq)) at ``times`` (k,) [s].

    Each frame shows the last control step at or before its time; frames after the run's end
    (a fall stops the run) hold its last state.

    Raises
    ------
    ShapeError
        If ``t`` is not a non-empty vector or ``qpos`` has not one row per entry of ``t``.
    """
    steps, q = np.asarray(t, dtype=float), np.asarray(qpos, dtype=float)
    if steps.ndim != 1 or steps.size == 0:
        raise ShapeError("t", (None,), steps.shape)
    if q.ndim != 2 or q.shape[0] != steps.size:
        raise ShapeError("qpos", (steps.size, None), q.shape)
    index = np.searchsorted(steps, np.asarray(times, dtype=float) + 1e-9, side="right") - 1
    states: FloatArray = q[np.clip(index, 0, steps.size - 1)]
    return states


def video_record(runs: Mapping[str, BalanceRun], duration: float, fps: float
                 ) -> dict[str, Any]:
    """``{"fps", "t": frame times, name: states (k, nq) of that run}`` for a trial record."""
    times = frame_times(duration, fps)
    return {"fps": float(fps), "t": times.tolist(),
            **{name: video_states(run.t, run.qpos, times).tolist() for name, run in runs.items()}}


def write_video(experiment: str, runs: Sequence[FloatArray], labels: Sequence[str],
                times: FloatArray, path: Path, fps: float,
                platform_quat: FloatArray | None = None) -> Path | None:
    """A GIF of the ``runs`` (each (k, nq), one frame per ``times`` entry) side by side.

    ``platform_quat`` (k, 4), if given, tilts the platform in every run. Returns ``None`` (and
    prints a note for ``experiment``) where no OpenGL context can be made.
    """
    panels = []
    try:
        for qpos in runs:
            panels.append(render_tree_offscreen("hoap2", np.asarray(qpos), platform_quat,
                                                width=PANEL, height=PANEL, timeout=600.0))
    except RenderError as exc:
        print(f"{experiment}: no video rendered ({exc})")
        return None
    labelled = [label_frames(frames, [f"{label}  t = {t:4.1f} s" for t in times])
                for frames, label in zip(panels, labels, strict=True)]
    return save_gif(np.concatenate(labelled, axis=2), path, fps)


def video_from_record(experiment: str, video: Mapping[str, Any], labels: Mapping[str, str],
                      path: Path) -> Path | None:
    """:func:`write_video` of a :func:`video_record` (the runs ``labels`` names, in order).

    A ``"platform_quat"`` entry (k, 4) tilts the platform.
    """
    quat = video.get("platform_quat")
    return write_video(experiment, [np.array(video[name]) for name in labels],
                       list(labels.values()), np.array(video["t"]), path, float(video["fps"]),
                       None if quat is None else np.array(quat))
