"""``ch6-surfboard`` at smoke: without control the robot falls, with control it stands."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from ocskills.experiments import run_experiment


def test_ch6_surfboard_smoke(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # smoke: 6 s, tilts up to 0.25 rad and both winds: the open loop tips over (after the second
    # wind starts at 4 s), the two PD loops keep the robot up with the CoP inside the polygon
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "cache"))
    # with the video at 2 frames per second (off at smoke; it does not change the runs)
    result = run_experiment("ch6-surfboard", budget="smoke", executor="serial",
                            out_dir=tmp_path / "out", progress=False,
                            overrides={"video": True, "video_fps": 2.0})
    m = result.metrics
    assert set(m) == {"fell_without_control", "fell_with_control", "fall_time_without_s",
                      "max_cop_error_with_cm"}
    assert m["fell_without_control"] == 1.0 and m["fell_with_control"] == 0.0
    fall = m["fall_time_without_s"]
    assert fall is not None and 4.0 < fall < 6.0
    rec = result.records[0]
    cop = np.array(rec["with"]["cop"]) * 100
    assert np.all(np.abs(cop) <= np.array(rec["half_cm"]) + 0.5)  # 5 mm: the sensors' radius
    error = m["max_cop_error_with_cm"]
    assert error is not None and 0.0 < error < float(np.hypot(*rec["half_cm"]))
    assert rec["with"]["t"][-1] > 5.9 and rec["with"]["fall_time"] is None
    names = [p.name for p in result.figures]  # the pictures need an OpenGL context
    assert names in (["ch6_surfboard.png"],
                     ["ch6_surfboard.png", "ch6_surfboard_snapshots.png", "ch6_surfboard.gif"])
    assert len(rec["snapshots"]["qpos"]) == 4 and len(rec["snapshots"]["qpos"][0]) == 32
    # the video: frames at 0, 0.5, ..., 6 s; the fallen run holds its last state
    video = rec["video"]
    assert video["fps"] == 2.0 and video["t"] == [0.5 * k for k in range(13)]
    for name in ("with", "without"):
        assert np.array(video[name]).shape == (13, 32)
    assert np.array(video["platform_quat"]).shape == (13, 4)
    assert video["without"][-1] == video["without"][-2]  # fell before 5.5 s
    assert video["with"][-1] != video["with"][-2]
    if "ch6_surfboard.gif" in names:
        with Image.open(tmp_path / "out" / "ch6-surfboard" / "ch6_surfboard.gif") as gif:
            assert gif.size == (480, 240) and gif.info["duration"] == 500  # two 240 px runs
            assert sum(1 for _ in ImageSequence.Iterator(gif)) == 13
