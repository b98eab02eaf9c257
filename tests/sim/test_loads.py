"""Loads in MuJoCo only: mass and CoM of the loaded twin."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.robots.hoap2 import hoap2
from ocskills.sim.loads import add_load
from ocskills.sim.tree_build import build_tree_mjspec
from ocskills.sim.tree_twin import TreeTwin


def test_a_load_adds_its_mass_at_its_body() -> None:
    # 0.5 kg at the left hand tip: total mass + 0.5 kg (1e-12), and the CoM moves to the mass
    # weighted mean of the robot's CoM and the hand tip (1e-12 m) at q = 0
    spec = hoap2()
    plain = TreeTwin.from_spec(spec)
    mjspec = build_tree_mjspec(spec, 0.002)
    add_load(mjspec, "left_hand_tip", 0.5)
    loaded = TreeTwin(spec, mjspec)
    assert float(np.sum(loaded.model.body_mass)) == pytest.approx(7.15 + 0.5, abs=1e-12)
    qpos = plain.neutral()
    tip = plain.frame_placement("left_hand_tip", qpos)[:3, 3]
    expected = (7.15 * plain.com(qpos) + 0.5 * tip) / 7.65
    np.testing.assert_allclose(loaded.com(qpos), expected, atol=1e-12)


def test_load_bad_input() -> None:
    mjspec = build_tree_mjspec(hoap2(), 0.002)
    with pytest.raises(UnknownNameError, match="left_paw"):
        add_load(mjspec, "left_paw", 0.5)
    with pytest.raises(ConfigError, match="mass > 0"):
        add_load(mjspec, "left_hand_tip", 0.0)
