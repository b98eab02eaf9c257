"""CoP reference trajectories: the rounded rectangle and the figure eight."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError
from ocskills.movement.synergies.kinematic.references import figure_eight, rounded_rectangle


def test_rounded_rectangle_is_run_at_constant_speed_on_its_outline() -> None:
    # 4000 samples of one lap: equal chords (rel. 1e-5: a chord on a corner is shorter than its
    # arc by theta^2 / 24 = 2.4e-6), closed, perimeter 4(a - r) + 4(b - r) + 2 pi r (rel. 1e-5,
    # the same), extremes the half sides, every point on
    # a straight side or at distance r from its corner centre (1e-12 m)
    a, b, r = 0.03, 0.05, 0.01
    p = rounded_rectangle(np.linspace(0.0, 1.0, 4001), [a, b], r)
    chords = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert np.ptp(chords) < 1e-5 * chords.mean()
    np.testing.assert_allclose(p[0], [a, 0.0], atol=1e-15)
    np.testing.assert_allclose(p[-1], p[0], atol=1e-12)
    assert chords.sum() == pytest.approx(4 * (a - r) + 4 * (b - r) + 2 * np.pi * r, rel=1e-5)
    np.testing.assert_allclose(p.max(axis=0), [a, b], atol=1e-12)
    np.testing.assert_allclose(p.min(axis=0), [-a, -b], atol=1e-12)
    q = np.abs(p)
    corner = (q[:, 0] > a - r + 1e-12) & (q[:, 1] > b - r + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(q[corner] - [a - r, b - r], axis=1), r, atol=1e-12)
    side = ~corner
    assert np.all((np.abs(q[side, 0] - a) < 1e-12) | (np.abs(q[side, 1] - b) < 1e-12))
    # a quarter lap of a sharp square (from the middle of its front side, counter-clockwise)
    # ends at the middle of its left side
    np.testing.assert_allclose(rounded_rectangle(0.25, [0.02, 0.02], 0.0), [0.0, 0.02],
                               atol=1e-15)
    np.testing.assert_allclose(rounded_rectangle(0.0, [0.0, 0.0], 0.0), [0.0, 0.0])
    with pytest.raises(BoundsError, match="corner radius"):
        rounded_rectangle(0.0, [0.02, 0.01], 0.015)


def test_figure_eight_has_two_lobes() -> None:
    # origin at phase 0 and 1/2, the sideways extremes at 1/4 and 3/4 with x = 0 there,
    # forward extremes at 1/8 (A_x)
    amp = np.array([0.02, 0.04])
    p = figure_eight(np.array([0.0, 0.125, 0.25, 0.5, 0.75]), amp)
    np.testing.assert_allclose(p, [[0, 0], [0.02, 0.04 * np.sin(np.pi / 4)], [0, 0.04], [0, 0],
                                   [0, -0.04]], atol=1e-15)
