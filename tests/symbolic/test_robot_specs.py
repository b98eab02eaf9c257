"""Robot parameter sets: validation, derived quantities, generated URDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from ocskills.core import ModelError, UnknownNameError
from ocskills.robots.catalog import HUMANOID_MASS, robot_names, robot_spec
from ocskills.robots.chain_spec import POINT_INERTIA, LinkSpec, PlanarChainSpec


def test_every_robot_builds_a_urdf_with_all_joints() -> None:
    for name in robot_names():
        spec = robot_spec(name)
        root = ET.fromstring(spec.to_urdf())
        joints = [j.get("name") for j in root.iter("joint") if j.get("type") != "fixed"]
        assert tuple(joints) == spec.joint_names
        assert spec.torque_limits.shape == (len(spec.actuated_joints),)
        assert spec.actuation_matrix.shape == (spec.n_joints, len(spec.actuated_joints))


def test_thesis_parameters() -> None:
    pend = robot_spec("pendulum").links[0]
    # 2 kg at 0.5 m: inertia about the pivot 0.5 m l^2 = 0.5 and gravity torque m g l = g (m=l=1)
    assert pend.mass * pend.com**2 + pend.inertia == pytest.approx(0.5, abs=1e-8)
    assert pend.mass * pend.com == pytest.approx(1.0, abs=0)
    b2 = robot_spec("balancer2")
    np.testing.assert_array_equal(b2.torque_limits, [70.0, 500.0])
    np.testing.assert_array_equal(b2.joint_limits[0], [-0.8, -0.1])
    b4 = robot_spec("balancer4")
    np.testing.assert_array_equal(b4.torque_limits, [70.0, 500.0, 500.0, 250.0])
    # moving links carry 97.1 % of the 70 kg (the 2.9 % of the feet form the fixed base)
    assert b4.total_mass == pytest.approx(0.971 * HUMANOID_MASS, rel=1e-12)
    height = b4.base_height + sum(k.length for k in b4.links if k.direction > 0)
    assert 1.5 < height < 2.0  # joints up to the shoulder; the head adds the rest of the 2 m
    acro = robot_spec("acrobot")
    assert acro.actuated_joints == (1,)


def test_with_parameters_scales_consistently() -> None:
    spec = robot_spec("balancer4")
    new = spec.with_parameters(lengths=np.full(4, 1.0), masses=np.full(4, 2.0))
    for old, link in zip(spec.links, new.links, strict=True):
        assert link.com / link.length == pytest.approx(old.com / old.length, rel=1e-12)
        gyr_old = np.sqrt(old.inertia / old.mass) / old.length
        assert np.sqrt(link.inertia / link.mass) / link.length == pytest.approx(gyr_old, rel=1e-12)
    pend = robot_spec("pendulum").with_parameters(masses=np.array([3.0]))
    assert pend.links[0].inertia == POINT_INERTIA


def test_bad_specs_raise_model_error() -> None:
    good = LinkSpec("l", 1.0, 1.0, 0.5, 0.1)
    with pytest.raises(ModelError, match="no links"):
        PlanarChainSpec("r", ())
    with pytest.raises(ModelError, match="mass and inertia must be > 0"):
        PlanarChainSpec("r", (replace(good, mass=0.0),))
    with pytest.raises(ModelError, match="finite"):
        PlanarChainSpec("r", (replace(good, length=float("nan")),))
    with pytest.raises(ModelError, match="lower joint limit"):
        PlanarChainSpec("r", (replace(good, lower=1.0, upper=0.0),))
    with pytest.raises(ModelError, match="both joint limits"):
        PlanarChainSpec("r", (replace(good, lower=1.0),))
    with pytest.raises(UnknownNameError, match="valid robot names: acrobot"):
        robot_spec("hoap2")
