"""GIFs of rendered frames (``framework.animation``) and the ch. 6 video sampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.experiments.ch06_synergies.video import frame_times, video_states
from ocskills.experiments.framework.animation import label_frames, save_gif


def _frames(k: int, height: int = 24, width: int = 32) -> np.ndarray:
    # frame i is uniformly grey level 40 i: distinguishable after the GIF's palette
    levels = (40 * np.arange(k)).astype(np.uint8)
    return np.broadcast_to(levels[:, None, None, None], (k, height, width, 3)).copy()


def test_save_gif_keeps_frames_and_timing(tmp_path: Path) -> None:
    path = save_gif(_frames(5), tmp_path / "a" / "run.gif", fps=20.0)
    assert path == tmp_path / "a" / "run.gif"
    with Image.open(path) as gif:
        assert gif.size == (32, 24)
        assert gif.info["duration"] == 50 and gif.info["loop"] == 0  # 1000 / 20 ms, forever
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(gif)]
    assert len(frames) == 5
    for i, pixels in enumerate(frames):
        assert np.all(pixels == 40 * i)  # exact: 5 grey levels fit the palette
    assert not list((tmp_path / "a").glob("*.tmp"))  # written through a temporary file


def test_label_frames_writes_only_the_top_left(tmp_path: Path) -> None:
    frames = _frames(2, 60, 120)
    labelled = label_frames(frames, ["t = 0.0 s", "t = 0.1 s"])
    assert labelled.shape == frames.shape and labelled.dtype == np.uint8
    assert np.any(labelled[:, :20, :80] != frames[:, :20, :80])  # the caption
    np.testing.assert_array_equal(labelled[:, 30:], frames[:, 30:])  # nothing below it
    np.testing.assert_array_equal(frames, _frames(2, 60, 120))  # the input is not modified


def test_gif_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ShapeError, match=r"frames must have shape \(any, any, any, 3\)"):
        save_gif(np.zeros((4, 8, 8), dtype=np.uint8), tmp_path / "x.gif", fps=10.0)
    with pytest.raises(ShapeError, match=r"got dtype float64 \(need uint8 RGB images\)"):
        save_gif(np.zeros((1, 8, 8, 3)), tmp_path / "x.gif", fps=10.0)
    with pytest.raises(ConfigError, match=r"fps must be in \(0, 100\].*got 0"):
        save_gif(_frames(1), tmp_path / "x.gif", fps=0)
    with pytest.raises(ShapeError, match=r"captions must have shape \(2,\), got shape \(1,\)"):
        label_frames(_frames(2), ["one"])
    assert not (tmp_path / "x.gif").exists()


def test_frame_times() -> None:
    np.testing.assert_allclose(frame_times(1.0, 4.0), [0.0, 0.25, 0.5, 0.75, 1.0], atol=1e-15)
    np.testing.assert_allclose(frame_times(0.3, 10.0), [0.0, 0.1, 0.2, 0.3], atol=1e-15)


def test_video_states_hold_the_last_state_after_a_fall() -> None:
    # a run at 8 ms control steps that stopped (fell) at 0.04 s; states numbered by their step
    t = 0.008 * np.arange(6)
    qpos = np.repeat(np.arange(6.0)[:, None], 3, axis=1)
    states = video_states(t, qpos, np.array([0.0, 0.008, 0.02, 0.04, 0.1, 1.0]))
    # exact step times pick their own step, 0.02 s the step before (0.016 s), later ones the last
    np.testing.assert_array_equal(states[:, 0], [0, 1, 2, 5, 5, 5])
    assert states.shape == (6, 3)
    with pytest.raises(ShapeError, match=r"qpos must have shape \(6, any\), got shape \(5, 3\)"):
        video_states(t, qpos[:5], np.array([0.0]))
    with pytest.raises(ShapeError, match=r"t must have shape \(any,\), got shape \(0,\)"):
        video_states(np.zeros(0), np.zeros((0, 3)), np.array([0.0]))
