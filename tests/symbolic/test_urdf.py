"""URDF parser: the description of the built-in robots, general trees, and malformed input."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core import ModelError
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.robots.urdf import parse_urdf, rpy_matrix

INERTIAL = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'


def _robot(body: str, name: str = "r") -> str:
    return f'<robot name="{name}">{body}</robot>'


def _link(name: str) -> str:
    return f'<link name="{name}">{INERTIAL}</link>'


def _joint(name: str, parent: str, child: str, jtype: str = "revolute", extra: str = "") -> str:
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'{extra}</joint>'
    )


def test_builtin_robots_parse_to_their_spec() -> None:
    for name in robot_names():
        spec = robot_spec(name)
        tree = parse_urdf(spec.to_urdf())
        assert tree.name == name and tree.root == "base"
        assert tree.joint_names == spec.joint_names
        for link, joint in zip(spec.links, tree.moving_joints, strict=True):
            parsed = tree.links[link.name]
            assert parsed.mass == link.mass
            np.testing.assert_array_equal(parsed.com, [0.0, 0.0, link.direction * link.com])
            assert parsed.inertia[1, 1] == link.inertia  # about the joint axis (y)
            np.testing.assert_array_equal(joint.axis, [0.0, spec.axis, 0.0])
            assert joint.effort == link.effort
            assert joint.lower == (-np.inf if link.lower is None else link.lower)
            assert joint.upper == (np.inf if link.upper is None else link.upper)
        tips = [j for j in tree.joints if not j.moving]
        assert [j.child for j in tips] == [spec.tip_frame(i) for i in range(spec.n_joints)]


def test_rpy_matrix_is_rz_ry_rx() -> None:
    r, p, y = 0.3, -0.7, 1.1

    def rx(a: float) -> np.ndarray:
        return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])

    def ry(a: float) -> np.ndarray:
        return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])

    def rz(a: float) -> np.ndarray:
        return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])

    # tolerance 1e-15: the same products in another order
    np.testing.assert_allclose(rpy_matrix(np.array([r, p, y])), rz(y) @ ry(p) @ rx(r),
                               atol=1e-15)


def test_inertial_origin_rotates_the_inertia_and_axis_is_normalized() -> None:
    text = _robot(
        '<link name="base"/><link name="a"><inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 1.5"/>'
        '<mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/>'
        '</inertial></link>'
        + _joint("j", "base", "a", "prismatic",
                 '<axis xyz="0 3 4"/><limit lower="-1" upper="2" effort="7" velocity="1"/>')
    )
    tree = parse_urdf(text)
    link = tree.links["a"]
    rot = rpy_matrix(np.array([0, 0, 1.5]))
    # tolerance 1e-15: R diag(1, 2, 3) R^T computed the same way
    np.testing.assert_allclose(link.inertia, rot @ np.diag([1.0, 2.0, 3.0]) @ rot.T, atol=1e-15)
    np.testing.assert_array_equal(link.com, [0.1, 0.2, 0.3])
    joint = tree.joints[0]
    np.testing.assert_allclose(joint.axis, [0.0, 0.6, 0.8], atol=1e-15)
    assert (joint.lower, joint.upper, joint.effort) == (-1.0, 2.0, 7.0)


def test_general_tree_is_ordered_depth_first_in_document_order() -> None:
    body = "".join(_link(n) for n in ("base", "a", "b", "c", "d"))
    body += _joint("jc", "a", "c") + _joint("ja", "base", "a") + _joint("jb", "base", "b")
    body += _joint("jd", "a", "d", "fixed")
    tree = parse_urdf(_robot(body))
    assert [j.name for j in tree.joints] == ["ja", "jc", "jd", "jb"]
    assert tree.joint_names == ("ja", "jc", "jb")
    assert tree.root == "base"


BASE = _link("base") + _link("a")

MALFORMED = {
    "malformed XML": ("<robot><link name='a'>", "malformed URDF XML"),
    "no robot element": ("<model name='x'/>", "root element must be <robot>"),
    "no link": (_robot(""), "has no <link>"),
    "unnamed link": (_robot("<link/>"), "without a name"),
    "duplicate link": (_robot(_link("a") + _link("a")), "link 'a' is defined twice"),
    "unknown parent": (_robot(BASE + _joint("j", "nope", "a")), "parent link 'nope'"),
    "unknown child": (_robot(BASE + _joint("j", "base", "nope")), "child link 'nope'"),
    "missing child": (
        _robot(BASE + '<joint name="j" type="fixed"><parent link="base"/></joint>'),
        "joint 'j' has no <child",
    ),
    "two parents": (
        _robot(BASE + _link("b") + _joint("j1", "base", "a") + _joint("j2", "b", "a")),
        "link 'a' has two parents",
    ),
    "cycle": (
        _robot(_link("a") + _link("b") + _joint("j1", "a", "b") + _joint("j2", "b", "a")),
        "cycle",
    ),
    "cycle beside a root": (
        _robot(_link("r") + _link("a") + _link("b") + _joint("j1", "a", "b")
               + _joint("j2", "b", "a")),
        "cycle",
    ),
    "two roots": (_robot(BASE + _link("b") + _joint("j", "base", "a")), "not one tree"),
    "floating joint": (_robot(BASE + _joint("j", "base", "a", "floating")), "'floating'"),
    "planar joint": (_robot(BASE + _joint("j", "base", "a", "planar")), "'planar'"),
    "non-numeric origin": (
        _robot(BASE + _joint("j", "base", "a", extra='<origin xyz="0 zero 1"/>')),
        "<origin> of joint 'j'",
    ),
    "short origin": (
        _robot(BASE + _joint("j", "base", "a", extra='<origin rpy="0 1"/>')),
        "three finite numbers",
    ),
    "non-numeric limit": (
        _robot(BASE + _joint("j", "base", "a", extra='<limit effort="lots"/>')),
        "<limit> of joint 'j': attribute effort='lots'",
    ),
    "non-numeric mass": (
        _robot('<link name="base"><inertial><mass value="heavy"/></inertial></link>'),
        "<mass> of link 'base'",
    ),
    "negative mass": (
        _robot('<link name="base"><inertial><mass value="-1"/></inertial></link>'),
        "mass must be finite and >= 0",
    ),
    "zero axis": (
        _robot(BASE + _joint("j", "base", "a", extra='<axis xyz="0 0 0"/>')),
        "axis must not be zero",
    ),
    "inverted limits": (
        _robot(BASE + _joint("j", "base", "a", extra='<limit lower="1" upper="0" effort="1"/>')),
        "lower limit 1.0 > upper limit 0.0",
    ),
    "self loop": (_robot(BASE + _joint("j", "a", "a")), "to itself"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_urdf_raises_model_error_naming_the_problem(case: str) -> None:
    text, message = MALFORMED[case]
    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace("[", r"\[")):
        parse_urdf(text)
