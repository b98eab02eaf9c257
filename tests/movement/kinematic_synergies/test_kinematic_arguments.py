"""Polygon scaling, keyframe joints and the PD loop of eq. (6.7) without the robot.

The tests that kill the survivors of the mutation run of ``polygon.py``, ``joint_motion.py`` and
``balance.py`` (docs/mutation/movement_templates_kinematic.md): ``y = c + h s`` and its inverse
on a non-square rectangle, one keyframe held, integer targets, the parameter loop's integration
and saturation on a stub that maps ``s`` to itself, and every message in full.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
)
from ocskills.movement.synergies.kinematic import (
    BalanceController,
    Gains,
    JointMotion,
    KinematicSynergies,
    SynergyTable,
    check_synergy_parameters,
    keyframe_trajectory,
    support_polygon,
    synergy_rate,
)
from ocskills.movement.synergies.kinematic.balance import (
    ParameterLoop,
    check_loop,
    step_parameters,
)


def test_polygon_scaling_and_its_inverse() -> None:
    # Sec. 6.3.1: y = c + h s on a 4 x 1 rectangle at (2, -0.5), z of the corners ignored;
    # parameters() inverts target(); exact on these binary fractions
    poly = support_polygon([[0.0, -1.0, 0.3], [4.0, 0.0, 0.0], [1.0, -0.5, 0.1]])
    np.testing.assert_array_equal(poly.center, [2.0, -0.5])
    np.testing.assert_array_equal(poly.half, [2.0, 0.5])
    s = np.array([[0.5, -1.0], [-0.25, 0.75]])
    xy = poly.target(s)
    np.testing.assert_array_equal(xy, [[3.0, -1.0], [1.5, -0.125]])
    np.testing.assert_array_equal(poly.parameters(xy), s)
    with pytest.raises(NonFiniteError, match=r"^xy must be finite"):
        poly.parameters([np.nan, 0.0])
    with pytest.raises(ShapeError, match=r"^corners must have shape \(any, any\), got shape "
                                         r"\(4,\)$"):
        support_polygon([0.0, 1.0, 2.0, 3.0])
    with pytest.raises(BoundsError, match=r"^the sole corners span no area \(extents \[2\.0, "
                                          r"0\.0\] m\)$"):
        support_polygon([[1.0, 2.0], [3.0, 2.0]])


def test_synergy_parameters_inside_the_borders() -> None:
    np.testing.assert_array_equal(check_synergy_parameters([-1.0, 1.0]), [-1.0, 1.0])
    for bad, shown in (([0.0, 1.5], "1.5"), ([[1.5, 0.0], [0.0, -3.0]], "1.5"),
                       ([[0.0, 0.0], [0.0, -3.0]], "-3.0")):
        with pytest.raises(BoundsError, match=rf"^s must lie in \[-1, 1\] \(the support "
                                              rf"polygon's borders\), got {shown}$"):
            check_synergy_parameters(bad)
    with pytest.raises(BoundsError, match=r"^s0 must lie in \[-1, 1\]"):
        check_synergy_parameters([1.0000001], "s0")
    with pytest.raises(NonFiniteError, match=r"^s must be finite"):
        check_synergy_parameters([np.nan])


def test_one_keyframe_is_held_and_times_are_checked() -> None:
    # a single keyframe is a constant trajectory, shape (..., j)
    out = keyframe_trajectory([0.5], [[1.0, -2.0]], [0.0, 0.5, 3.0])
    np.testing.assert_array_equal(out, [[1.0, -2.0]] * 3)
    assert keyframe_trajectory([0.5], [[1.0, -2.0]], 7.0).shape == (2,)
    with pytest.raises(ShapeError, match=r"^times must have shape \(any,\), got shape \(1, 2\)$"):
        keyframe_trajectory([[0.0, 1.0]], [[0.0], [1.0]], 0.0)
    with pytest.raises(ShapeError, match=r"^values must have shape \(2, any\), got shape "
                                         r"\(3, 1\)$"):
        keyframe_trajectory([0.0, 1.0], [[0.0], [1.0], [2.0]], 0.0)
    with pytest.raises(ConfigError, match=r"^keyframe times must be strictly increasing, got "
                                          r"\[1\.0, 0\.5\]$"):
        keyframe_trajectory([1.0, 0.5], [[0.0], [1.0]], 0.0)


def test_joint_motion_without_fixed_joints_on_integer_targets() -> None:
    # targets given as integers come back as floats with the moved joint's angle (0.4 at t = 1)
    motion = JointMotion(["a", "b", "c"], {}, [0.0, 1.0], {"b": [0.0, 0.4]})
    out = motion(1.0, [1, 2, 3])  # type: ignore[arg-type]
    np.testing.assert_array_equal(out, [1.0, 0.4, 3.0])
    held = JointMotion(["a", "b", "c"], {"c": -0.5}, [0.0, 1.0], {})
    np.testing.assert_array_equal(held(0.3, np.zeros(3)), [0.0, 0.0, -0.5])
    with pytest.raises(UnknownNameError, match=r"^unknown joint 'd'; valid joint names: a, b, c$"):
        JointMotion(["a", "b", "c"], {"d": 0.0}, [0.0], {})
    with pytest.raises(ShapeError, match=r"^times must have shape \(any,\), got shape \(1, 2\)$"):
        JointMotion(["a", "b", "c"], {}, [[0.0, 1.0]], {})  # type: ignore[list-item]


class Identity(ParameterLoop):
    """The loop's targets are its parameters."""

    def targets(self, s: np.ndarray) -> np.ndarray:
        return np.array(s)


def test_parameter_loop_integrates_the_pd_rate_and_saturates() -> None:
    # eq. (6.7): first step without a derivative kick, then K_D (e - e_prev) / dt; s clipped to
    # [-1, 1] on both sides; round-off tolerance 1e-12
    loop = Identity(Gains(50.0, 0.1), 0.01, s0=(0.2, -0.1))
    q = loop.update(cop=[0.0, 0.01], reference=[0.02, 0.0])
    e1 = np.array([0.02, -0.01])
    np.testing.assert_allclose(q, [0.2, -0.1] + 0.01 * 50.0 * e1, atol=1e-12)
    q2 = loop.update(cop=[0.01, 0.0], reference=[0.02, 0.0])
    e2 = np.array([0.01, 0.0])
    np.testing.assert_allclose(q2, q + 0.01 * (50.0 * e2 + 0.1 * (e2 - e1) / 0.01), atol=1e-12)
    np.testing.assert_array_equal(loop.s, q2)
    np.testing.assert_array_equal(
        step_parameters(np.array([0.9, -0.9]), np.array([1.0, -1.0]), np.zeros(2), 0.1,
                        Gains(10.0, 0.0)), [1.0, -1.0])
    rate = synergy_rate([0.01, -0.02], [0.0, -0.01], 0.01, Gains(2.0, 0.5))
    np.testing.assert_allclose(
        step_parameters(np.array([0.1, 0.2]), np.array([0.01, -0.02]), np.array([0.0, -0.01]),
                        0.01, Gains(2.0, 0.5)), [0.1, 0.2] + 0.01 * rate, atol=1e-15)
    with pytest.raises(ShapeError, match=r"^cop must have shape \(2,\), got shape \(3,\)$"):
        loop.update(cop=[0.0, 0.0, 0.0], reference=[0.0, 0.0])
    with pytest.raises(ShapeError, match=r"^reference must have shape \(2,\), got shape \(1,\)$"):
        loop.update(cop=[0.0, 0.0], reference=[0.0])
    with pytest.raises(ShapeError, match=r"^error must have shape \(2,\), got shape \(1,\)$"):
        synergy_rate([0.0], [0.0, 0.0], 0.01, Gains(1.0, 0.0))
    with pytest.raises(ShapeError, match=r"^previous must have shape \(2,\), got shape \(1,\)$"):
        synergy_rate([0.0, 0.0], [0.0], 0.01, Gains(1.0, 0.0))


def test_loop_arguments_at_their_boundaries() -> None:
    check_loop(Gains(0.0, 0.0), 1e-4)  # zero gains and a short step are valid
    for gains in (Gains(-1.0, 0.0), Gains(0.0, -1e-9), Gains(np.inf, 0.0), Gains(1e308, 1e308),
                  Gains(np.nan, 0.0)):
        with pytest.raises(ConfigError, match=r"^gains must be finite and >= 0, got Gains\("):
            check_loop(gains, 0.01)
    for dt in (0.0, -0.01, np.inf, np.nan):
        with pytest.raises(ConfigError, match=r"^control step must be > 0 \[s\], got "):
            check_loop(Gains(1.0, 0.0), dt)
    loop = Identity(Gains(1.0, 0.0), 0.5)
    assert loop.dt == 0.5 and loop.gains == Gains(1.0, 0.0)
    np.testing.assert_array_equal(loop.s, [0.0, 0.0])
    with pytest.raises(ShapeError, match=r"^s0 must have shape \(2,\), got shape \(3,\)$"):
        Identity(Gains(1.0, 0.0), 0.01, s0=(0.0, 0.0, 0.0))
    with pytest.raises(BoundsError, match=r"^s0 must lie in \[-1, 1\]"):
        Identity(Gains(1.0, 0.0), 0.01, s0=(0.0, -1.5))
    with pytest.raises(ConfigError, match=r"^control step must be > 0"):
        Identity(Gains(1.0, 0.0), 0.0)


def test_balance_controller_targets_are_the_synergies_at_s() -> None:
    # two 3-entry tables on 2 joints: q = q_init + dq_x(s_x) + dq_y(s_y) at the integrated s
    # (linear interpolation between the entries); round-off tolerance 1e-12
    grid = np.array([-1.0, 0.0, 1.0])
    zeros = np.zeros((3, 2))
    tx = SynergyTable(0, grid, np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]]), zeros,
                      np.zeros((3, 3)), np.zeros(3))
    ty = SynergyTable(1, grid, np.array([[0.0, 0.3], [0.0, 0.0], [0.0, -0.3]]), zeros,
                      np.zeros((3, 3)), np.zeros(3))
    syn = KinematicSynergies(np.array([0.1, 0.2]), tx, ty, "jpi")
    ctrl = BalanceController(syn, Gains(50.0, 0.0), 0.01, s0=(0.5, 0.0))
    q = ctrl.update(cop=[0.0, 0.0], reference=[0.2, -0.4])
    np.testing.assert_allclose(ctrl.s, [0.6, -0.2], atol=1e-12)
    np.testing.assert_allclose(q, [0.1 + 0.2 * 0.6, 0.2 - 0.3 * -0.2], atol=1e-12)
    assert ctrl.synergies is syn and ctrl.gains == Gains(50.0, 0.0) and ctrl.dt == 0.01
    with pytest.raises(ConfigError, match=r"^gains must be finite and >= 0"):
        BalanceController(syn, Gains(-1.0, 0.0), 0.01)
