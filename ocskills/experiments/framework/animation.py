"""Animated GIFs for experiments: rendered frames written atomically.

Pillow (a matplotlib dependency) writes the file. Use :func:`save_gif` inside
``make_figures`` for frames such as those of
:func:`~ocskills.sim.tree_render.render_tree_offscreen`; :func:`label_frames` writes a caption
on each frame first.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.io import atomic_write_bytes


def _check_frames(frames: np.ndarray) -> np.ndarray:
    array = np.asarray(frames)
    expected = (None, None, None, 3)
    if array.ndim != 4 or array.shape[0] < 1 or array.shape[3] != 3:
        raise ShapeError("frames", expected, array.shape)
    if array.dtype != np.uint8:
        raise ShapeError("frames", expected, array.shape,
                         received=f"dtype {array.dtype} (need uint8 RGB images)")
    return array


def label_frames(frames: np.ndarray, captions: Sequence[str]) -> np.ndarray:
    """Copies of ``frames`` (k, height, width, 3) uint8 with ``captions[i]`` at frame i's top.

    Raises
    ------
    ShapeError
        If ``frames`` are not k RGB uint8 images or there are not k captions.
    """
    array = _check_frames(frames)
    if len(captions) != array.shape[0]:
        raise ShapeError("captions", (array.shape[0],), (len(captions),))
    out = np.empty_like(array)
    for i, (frame, caption) in enumerate(zip(array, captions, strict=True)):
        image = Image.fromarray(frame)
        ImageDraw.Draw(image).text((6, 4), caption, fill=(255, 255, 255), stroke_width=1,
                                  stroke_fill=(0, 0, 0))
        out[i] = np.asarray(image)
    return out


def save_gif(frames: np.ndarray, path: str | os.PathLike[str], fps: float) -> Path:
    """Write ``frames`` (k, height, width, 3) uint8 as a looping GIF at ``fps`` frames per second.

    Each frame is shown ``round(1000 / fps)`` ms (GIF players round to 10 ms); the file is
    written atomically and its path returned.

    Raises
    ------
    ShapeError
        If ``frames`` are not k >= 1 RGB uint8 images.
    ConfigError
        If ``fps`` is not in (0, 100].
    """
    array = _check_frames(frames)
    if not 0.0 < float(fps) <= 100.0:
        raise ConfigError(f"fps must be in (0, 100] frames per second, got {fps}")
    images = [Image.fromarray(frame) for frame in array]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=int(round(1000.0 / float(fps))), loop=0, optimize=False)
    return atomic_write_bytes(path, buf.getvalue())
