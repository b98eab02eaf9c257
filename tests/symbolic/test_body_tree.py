"""``body_tree``: the tree's structure, merged mass properties, point masses, massless bodies.

Written against survivors of the mutation run of ``symbolic/rigid_body.py``
(``docs/mutation/symbolic_costs_dynamics.md``). Every model is built inside its test (a model
built at import would not be tied to the test). Closed forms by hand; tolerance 1e-12 (the same
sums in another order) unless stated. No random draws.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core import ModelError
from ocskills.symbolic.model import SymbolicModel


def _robot(links: str, joints: str, name: str = "r") -> str:
    return f'<robot name="{name}"><link name="base"/>{links}{joints}</robot>'


def _joint(name: str, kind: str, parent: str, child: str, extra: str = "") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{extra}</joint>')


# a (1 kg, com 0.5 m up, 0.01 kg m^2) on j1; w (a 2 kg point mass) welded 1 m above a's
# origin; b on a prismatic joint from w, c on a continuous joint from a
STRUCTURE = _robot(
    '<link name="a"><inertial><origin xyz="0 0 0.5"/><mass value="1"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial></link>'
    '<link name="w"><inertial><mass value="2"/></inertial></link>'
    + "".join(f'<link name="{k}"><inertial><mass value="1"/>'
              '<inertia ixx="1" iyy="1" izz="1"/></inertial></link>' for k in "bc"),
    _joint("j1", "revolute", "base", "a", '<axis xyz="0 1 0"/>')
    + _joint("fw", "fixed", "a", "w", '<origin xyz="0 0 1"/>')
    + _joint("j2", "prismatic", "w", "b", '<axis xyz="0 0 1"/>')
    + _joint("j3", "continuous", "a", "c", '<origin xyz="0.2 0 0"/>'),
)


def test_tree_structure_and_merged_mass_properties() -> None:
    tree = SymbolicModel.from_urdf(STRUCTURE).tree
    assert tree.joint_names == ("j1", "j2", "j3")
    assert tree.joint_types == ("revolute", "prismatic", "revolute")  # continuous is revolute
    assert tree.parents == (-1, 0, 0)  # -1: the fixed base; j2 hangs from w, welded to body 0
    body, pose = tree.frames["base"]
    assert body == -1
    np.testing.assert_array_equal(pose, np.eye(4))
    welded = np.eye(4)
    welded[2, 3] = 1.0
    for frame in ("w", "fw"):  # a joint's frame is its child link's frame
        body, pose = tree.frames[frame]
        assert body == 0
        np.testing.assert_array_equal(pose, welded)
    assert tree.frames["j2"][0] == tree.frames["b"][0] == 1
    assert all(a.dtype == np.float64 for a in tree.axes)
    # body 0 = a + w: 3 kg with the center of mass at (1 * 0.5 + 2 * 1) / 3 = 5/6 m; about it
    # I_xx = I_yy = 0.01 + 1 (1/3)^2 + 2 (1/6)^2 = 0.01 + 1/6, I_zz = 0.01 (both on the z axis)
    assert tree.masses == (3.0, 1.0, 1.0)
    np.testing.assert_allclose(tree.coms[0], [0.0, 0.0, 5.0 / 6.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(tree.inertias[0], np.diag([0.01 + 1 / 6, 0.01 + 1 / 6, 0.01]),
                               rtol=0, atol=1e-12)


def test_point_masses_count() -> None:
    """A 1 kg point mass 0.5 m out on j1 (about y), a 0.5 kg one at the origin of a slider j2.

    The slider's mass sits at ``r = 0.5 + q2`` from the axis and moves radially, so
    ``M = [[1 * 0.5^2 + 0.5 r^2, 0], [0, 0.5]]``; neither link has an inertia tensor.
    """
    urdf = _robot(
        '<link name="a"><inertial><origin xyz="0 0 0.5"/><mass value="1"/></inertial></link>'
        '<link name="b"><inertial><mass value="0.5"/></inertial></link>',
        _joint("j1", "revolute", "base", "a", '<axis xyz="0 1 0"/>')
        + _joint("j2", "prismatic", "a", "b", '<origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>'),
    )
    model = SymbolicModel.from_urdf(urdf)
    assert model.tree.masses == (1.0, 0.5)
    for q in ([0.0, 0.0], [0.7, -0.2], [-1.3, 0.4]):
        r = 0.5 + q[1]
        expected = np.array([[0.25 + 0.5 * r**2, 0.0], [0.0, 0.5]])
        np.testing.assert_allclose(model.mass_matrix(q), expected, rtol=0, atol=1e-12)


def test_a_massless_link_with_inertia_is_moved() -> None:
    """A flywheel of zero mass and ``I_zz = 0.2 kg m^2`` on a joint about z: ``M = [[0.2]]``."""
    urdf = _robot(
        '<link name="f"><inertial><mass value="0"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.2"/></inertial></link>',
        _joint("j", "continuous", "base", "f", '<axis xyz="0 0 1"/>'),
    )
    model = SymbolicModel.from_urdf(urdf)
    np.testing.assert_allclose(model.mass_matrix([0.4]), [[0.2]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(model.tree.coms[0], np.zeros(3))


def test_a_massless_intermediate_body_has_zero_properties() -> None:
    """A universal joint's dummy link (no inertial): zero mass, center and inertia, no NaN."""
    urdf = _robot(
        '<link name="dummy"/><link name="rod"><inertial><origin xyz="0 0 -0.4"/>'
        '<mass value="2"/><inertia ixx="0.03" iyy="0.03" izz="0.001"/></inertial></link>',
        _joint("ux", "continuous", "base", "dummy")
        + _joint("uy", "continuous", "dummy", "rod", '<axis xyz="0 1 0"/>'),
    )
    model = SymbolicModel.from_urdf(urdf)
    assert model.tree.masses == (0.0, 2.0)
    np.testing.assert_array_equal(model.tree.coms[0], np.zeros(3))
    np.testing.assert_array_equal(model.tree.inertias[0], np.zeros((3, 3)))
    # about x the whole rod swings (0.03 + 2 * 0.4^2 at uy = 0), about y only the rod's own
    mm = model.mass_matrix([0.0, 0.0])
    np.testing.assert_allclose(mm, np.diag([0.03 + 0.32, 0.03 + 0.32]), rtol=0, atol=1e-12)


def test_a_joint_that_moves_no_mass_is_named_in_full() -> None:
    """j1 moves a (1 kg); j2 moves only the empty link b: the message names j2, not j1."""
    urdf = _robot(
        '<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/>'
        '</inertial></link><link name="b"/>',
        _joint("j1", "continuous", "base", "a") + _joint("j2", "continuous", "a", "b"),
        name="arm",
    )
    with pytest.raises(ModelError, match=(
            r"^robot 'arm': joint 'j2' moves no mass \(its child link and all links beyond it "
            r"have no <inertial> mass or inertia\), so M\(q\) is singular$")):
        SymbolicModel.from_urdf(urdf)
