"""TreeSpec: validation errors, box inertias, joint order, URDF round trip, chains as trees."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.robots.biped import small_biped
from ocskills.robots.catalog import robot_names, robot_spec, tree_robot_names, tree_robot_spec
from ocskills.robots.tree_elements import (
    BodySpec,
    ContactBoxSpec,
    FrameSpec,
    InertialSpec,
    JointSpec,
    SensorSpec,
    box_inertial,
)
from ocskills.robots.tree_spec import TreeSpec
from ocskills.robots.urdf import parse_urdf, rpy_matrix

BOX = box_inertial(1.0, (0.1, 0.2, 0.3))


def _tree(**changes: Any) -> TreeSpec:
    """A 2-body tree (root + one link), with fields replaced by ``changes``."""
    fields: dict[str, Any] = {
        "name": "t",
        "bodies": (BodySpec("root", inertial=BOX),
                   BodySpec("link", "root", JointSpec("j", (0, 1, 0), lower=-1.0, upper=1.0),
                            BOX)),
        "frames": (FrameSpec("tip", "link", (0, 0, 0.5)),),
        "contacts": (ContactBoxSpec("pad", "tip", (0.1, 0.1, 0.01)),),
        "sensors": (SensorSpec("touch", "tip"),),
        "floating_base": True,
    }
    fields.update(changes)
    return TreeSpec(**fields)


def _link(**changes: Any) -> BodySpec:
    return replace(_tree().bodies[1], **changes)


def test_valid_tree_builds() -> None:
    spec = _tree()
    assert spec.joint_names == ("j",)
    assert spec.total_mass == 2.0


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"bodies": ()}, "has no bodies"),
        ({"bodies": (BodySpec("root", inertial=BOX), _link(parent="ghost"))},
         "body 'link': unknown parent body 'ghost'; valid: root"),
        ({"bodies": (BodySpec("root", inertial=BOX), _link(), _link())},
         "duplicate body/frame name 'link'"),
        ({"frames": (FrameSpec("link", "root"),)}, "duplicate body/frame name 'link'"),
        ({"bodies": (BodySpec("root", inertial=BOX), _link(),
                     _link(name="other"))}, "duplicate joint name 'j'"),
        ({"bodies": (BodySpec("root", inertial=BOX),
                     _link(inertial=InertialSpec(0.0, (0, 0, 0), BOX.inertia)))},
         "body 'link': mass must be finite and > 0"),
        ({"bodies": (BodySpec("root", inertial=BOX),
                     _link(inertial=InertialSpec(1.0, (0, 0, 0), (1.0, 0, 0, -1.0, 0, 1.0))))},
         "body 'link': inertia must be symmetric positive definite"),
        ({"bodies": (BodySpec("root", inertial=BOX),
                     _link(inertial=InertialSpec(1.0, (0, 0, 0), (1.0, 0, 0, 1.0, 0, 3.0))))},
         "violate the triangle inequality"),
        ({"bodies": (BodySpec("root", inertial=BOX),
                     _link(joint=JointSpec("j", (0, 1, 0), lower=1.0, upper=-1.0)))},
         "joint 'j': lower position limit 1.0 > upper limit -1.0"),
        ({"bodies": (BodySpec("root", inertial=BOX),
                     _link(joint=JointSpec("j", (0, 0, 0))))},
         "joint 'j': the axis must not be zero"),
        ({"bodies": (BodySpec("root", inertial=BOX),
                     _link(joint=JointSpec("j", (0, 1, 0), effort=-1.0)))}, "effort must be"),
        ({"bodies": (BodySpec("root"), _link())}, "floating root body 'root' needs an inertial"),
        ({"bodies": (BodySpec("root", inertial=BOX), _link(inertial=None))},
         "a moving body needs an inertial"),
        ({"bodies": (_link(),)}, "the first body 'link' must be the root"),
        ({"frames": (FrameSpec("tip", "nowhere"),)}, "frame 'tip': unknown parent body 'nowhere'"),
        ({"sensors": (SensorSpec("touch", "ghost"),)}, "sensor 'touch': unknown frame 'ghost'"),
        ({"sensors": (SensorSpec("touch", "tip", "pressure"),)},
         "unknown sensor kind 'pressure'; valid: touch, force"),
        ({"sensors": (SensorSpec("touch", "tip", radius=0.0),)}, "radius must be > 0"),
        ({"contacts": (ContactBoxSpec("pad", "tip", (0.1, 0.0, 0.01)),)}, "size must be > 0"),
        ({"contacts": (ContactBoxSpec("pad", "ghost", (0.1, 0.1, 0.01)),)},
         "contact 'pad': unknown frame 'ghost'"),
        ({"sensors": (SensorSpec("pad", "tip"),)}, "duplicate contact/sensor name 'pad'"),
        ({"frames": (FrameSpec("tip", "link", (0, float("nan"), 0)),)},
         "xyz must be three finite numbers"),
    ],
)
def test_validation_errors_name_the_item(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        _tree(**changes)


def test_box_inertial_is_the_solid_box() -> None:
    # I_xx = m (sy^2 + sz^2) / 12 and cyclic; exact up to round-off (1e-15 relative)
    ine = box_inertial(12.0, (1.0, 2.0, 3.0), com=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(ine.matrix, np.diag([13.0, 10.0, 5.0]), rtol=1e-15)
    assert ine.com == (0.1, 0.2, 0.3)


def test_joint_order_is_depth_first_from_the_root() -> None:
    spec = small_biped()
    assert spec.joint_names[:5] == ("waist", "left_hip_roll", "left_hip_pitch", "left_knee",
                                    "left_ankle_pitch")
    assert spec.n_joints == 9
    assert parse_urdf(spec.to_urdf()).joint_names == spec.joint_names
    with pytest.raises(UnknownNameError, match="unknown frame 'nose'"):
        spec.frame("nose")


@pytest.mark.parametrize("spec", [small_biped(), *(robot_spec(n).to_tree() for n in robot_names())],
                         ids=lambda s: s.name)
def test_urdf_round_trip(spec: TreeSpec) -> None:
    # write -> parse gives the same tree: masses, CoMs, inertias, joint poses, axes, limits,
    # frames (exact: repr() round-trips doubles; the axes are unit vectors)
    tree = parse_urdf(spec.to_urdf())
    assert tree.root == spec.root.name
    for body in spec.bodies:
        link = tree.links[body.name]
        if body.inertial is None:
            assert link.mass == 0.0
            continue
        assert link.mass == body.inertial.mass
        np.testing.assert_array_equal(link.com, body.inertial.com)
        np.testing.assert_array_equal(link.inertia, body.inertial.matrix)
    joints = {j.name: j for j in tree.joints}
    for body in spec.moving_bodies:
        assert body.joint is not None
        joint = joints[body.joint.name]
        assert (joint.parent, joint.child) == (body.parent, body.name)
        np.testing.assert_array_equal(joint.xyz, body.joint.xyz)
        np.testing.assert_array_equal(joint.rpy, body.joint.rpy)
        np.testing.assert_array_equal(joint.axis, body.joint.axis)
        lower = -np.inf if body.joint.lower is None else body.joint.lower
        upper = np.inf if body.joint.upper is None else body.joint.upper
        assert (joint.lower, joint.upper) == (lower, upper)
        assert (joint.effort, joint.velocity) == (body.joint.effort, body.joint.velocity)
    for frame in spec.frames:
        fixed = joints[f"{frame.name}_fixed"]
        assert (fixed.type, fixed.parent, fixed.child) == ("fixed", frame.parent, frame.name)
        np.testing.assert_array_equal(fixed.xyz, frame.xyz)
        np.testing.assert_array_equal(rpy_matrix(fixed.rpy), rpy_matrix(np.array(frame.rpy)))
    assert len(tree.joints) == spec.n_joints + len(spec.frames)


def test_planar_chain_is_a_tree_with_the_same_urdf() -> None:
    # the chain's URDF is the tree writer's output for chain.to_tree(), with the chain's header
    chain = robot_spec("balancer4")
    tree = chain.to_tree()
    assert not tree.floating_base
    assert tree.joint_names == chain.joint_names
    assert tree.frame_names == tuple(chain.tip_frame(i) for i in range(chain.n_joints))
    assert tree.total_mass == chain.total_mass
    text = chain.to_urdf()
    assert "generated by ocskills.robots.chain_spec" in text
    assert text.replace("ocskills.robots.chain_spec", "ocskills.robots.tree_spec").replace(
        "ocskills.robots.model_files.write_models()", "spec.to_urdf()") == tree.to_urdf()
    # structural zeros are written as integers, parameter values as repr(float)
    assert '<origin xyz="0 0 0.078" rpy="0 0 0"/>' in text
    assert '<axis xyz="0 -1 0"/>' in text


def test_tree_catalogue() -> None:
    assert tree_robot_names() == ("small_biped", "hoap2")
    spec = tree_robot_spec("small_biped")
    assert spec.floating_base and spec.total_mass == pytest.approx(4.9, abs=1e-12)
    assert len([s for s in spec.sensors if s.kind == "touch"]) == 8
    with pytest.raises(UnknownNameError, match="valid tree robot names: hoap2, small_biped"):
        tree_robot_spec("hoap3")
