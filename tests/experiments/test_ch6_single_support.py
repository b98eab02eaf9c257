"""``ch6-single-support`` at smoke: the kick topples the robot without control, not with."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocskills.experiments import run_experiment


def test_ch6_single_support_smoke(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # smoke: 20 intervals, 8 s; the kick (waist 1.2 rad forward, the right leg swung back and
    # kicked forward at 6.5-6.8 s) tips the uncontrolled robot over its toes after the kick
    # (7.2 s here; the thesis: about 7.5 s), DS-KS and SS-KS keep it on its left foot
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "cache"))
    # with the video at 1 frame per second (off at smoke; it does not change the runs)
    result = run_experiment("ch6-single-support", budget="smoke", executor="serial",
                            out_dir=tmp_path / "out", progress=False,
                            overrides={"video": True, "video_fps": 1.0})
    m = result.metrics
    assert set(m) == {"fell_ds_ks", "fell_ss_ks", "fell_without_control",
                      "fall_time_without_s"}
    assert m["fell_ds_ks"] == 0.0 and m["fell_ss_ks"] == 0.0
    assert m["fell_without_control"] == 1.0
    fall = m["fall_time_without_s"]
    assert fall is not None and 6.5 < fall < 8.0  # after the kick starts
    rec = result.records[0]
    # DS-KS starts at the weight shift (s_y ~ 0.55: the left sole's centre), SS-KS at 0
    assert rec["ds"]["s"][0][1] == pytest.approx(rec["s0_ds"][1], abs=1e-9)
    assert 0.4 < rec["s0_ds"][1] < 0.7 and rec["ss"]["s"][0] == [0.0, 0.0]
    # with control the CoP reaches the sole's front edge (half extents 4.75 x 3.25 cm) only
    # during the fast kick and is back within 2 cm of the centre in the last 0.5 s (1.7 here)
    half = np.array(rec["half_cm"]["ss"])
    for mode in ("ds", "ss"):
        assert np.all(np.array(rec[mode]["max_error_cm"]) <= half + 1e-6)
        t = np.array(rec[mode]["t"])
        error = np.abs(np.array(rec[mode]["error"])[t > 7.5]) * 100
        assert t[-1] > 7.9 and np.max(error) < 2.0
    # without control the error reaches the sole's front edge before the fall
    assert rec["none"]["max_error_cm"][0] == pytest.approx(half[0], abs=0.05)
    names = [p.name for p in result.figures]  # the pictures need an OpenGL context
    assert names[:2] == ["ch6_single_support.png", "ch6_kick.png"]
    assert len(rec["snapshots"]["qpos"]) == 4
    video = rec["video"]  # three runs side by side, frames at 0, 1, ..., 8 s
    assert video["t"] == [float(k) for k in range(9)]
    assert all(np.array(video[mode]).shape == (9, 32) for mode in ("ds", "ss", "none"))
    assert names[2:] in ([], ["ch6_single_support_snapshots.png", "ch6_single_support.gif"])
