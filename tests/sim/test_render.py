"""Off-screen rendering of postures (skipped where this machine has no OpenGL context)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import RenderError, ShapeError
from ocskills.sim.render import render_offscreen


def test_render_offscreen_draws_the_posture() -> None:
    upright, bent = np.zeros(4), np.array([0.3, 1.0, -1.2, 0.5])
    try:
        frames = render_offscreen("balancer4", np.stack([upright, bent, upright]), width=64,
                                  height=80)
    except RenderError as exc:
        pytest.skip(f"no off-screen rendering here: {exc}")
    assert frames.shape == (3, 80, 64, 3) and frames.dtype == np.uint8
    assert frames[0].max() > 0  # the lit floor and links, not a black image
    np.testing.assert_array_equal(frames[0], frames[2])  # same posture, same picture
    assert np.mean(frames[0] != frames[1]) > 0.01  # another posture, another picture


def test_render_offscreen_refuses_bad_postures() -> None:
    with pytest.raises(ShapeError, match="postures"):
        render_offscreen("balancer4", np.zeros(4))


def test_failed_rendering_is_a_render_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")  # mujoco refuses it at import
    with pytest.raises(RenderError, match="no-such-backend"):
        render_offscreen("balancer4", np.zeros((1, 4)))
