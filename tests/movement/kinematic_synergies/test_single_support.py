"""Single support: the weight shift, the SS-KS tables on the left sole, the kick's keyframes."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.movement.synergies.kinematic import (
    JpiTwoStep,
    KinematicSynergies,
    SynergySetup,
    build_synergies,
    chain_joints,
    pcom_of_postures,
)
from ocskills.movement.synergies.kinematic.joint_motion import JointMotion, keyframe_trajectory
from ocskills.movement.synergies.kinematic.single_support import (
    lifted_posture,
    single_support_setup,
    weight_shift,
)

#: The right leg lifted by 2.6 cm (knee 1.2 rad), as in the ch6-single-support budgets.
LIFT = {"right_hip_pitch": -0.6, "right_knee": 1.2, "right_ankle_pitch": -0.6}


@pytest.fixture(scope="module")
def shifted(setup: SynergySetup,
            placo_synergies: KinematicSynergies) -> tuple[np.ndarray, np.ndarray]:
    """DS-KS parameters and posture of the weight shift with the right leg lifted."""
    return weight_shift(setup, placo_synergies, LIFT)


@pytest.fixture(scope="module")
def ss_setup(setup: SynergySetup, shifted: tuple[np.ndarray, np.ndarray]) -> SynergySetup:
    """The single-support setup on the left sole."""
    return single_support_setup(setup, shifted[1])


def test_weight_shift_puts_the_pcom_over_the_left_sole(
    setup: SynergySetup, placo_synergies: KinematicSynergies,
    shifted: tuple[np.ndarray, np.ndarray],
) -> None:
    # the posture is q(s0) with the lifted joints overridden, its pCoM (Pinocchio, left sole
    # fixed) at the left sole's centre to 1e-7 m (the iteration's tolerance); s0 moves left
    # (s_y > 0) by about the sole's offset 3.9 cm / 7.15 cm = 0.55 (the lifted leg changes it)
    s0, q = shifted
    np.testing.assert_array_equal(q, lifted_posture(setup, placo_synergies.joint_targets(s0),
                                                    LIFT))
    pcom = pcom_of_postures(setup, q[None])[0] + setup.polygon.center
    np.testing.assert_allclose(pcom, setup.left_pose[:2, 3], atol=1e-7)
    assert 0.4 < s0[1] < 0.7 and abs(s0[0]) < 0.1


def test_single_support_polygon_is_the_left_sole(setup: SynergySetup,
                                                 ss_setup: SynergySetup) -> None:
    # the polygon is the left sole's 9.5 x 6.5 cm rectangle (1e-12 m) around the sole frame;
    # only the left leg is under the SS-KS; the left sole stays at its double-support rest pose
    np.testing.assert_allclose(ss_setup.polygon.half, [0.0475, 0.0325], atol=1e-12)
    np.testing.assert_allclose(ss_setup.polygon.center, setup.left_pose[:2, 3], atol=1e-12)
    assert ss_setup.synergy_joints == chain_joints(setup.spec, "left_sole")
    assert not ss_setup.double_support and ss_setup.right_joints == ()
    np.testing.assert_allclose(ss_setup.left_pose, setup.left_pose, atol=1e-12)


def test_ss_tables_reach_their_targets_with_the_support_foot_fixed(
    ss_setup: SynergySetup,
) -> None:
    # Each SS-KS entry (placo, 40 intervals) re-evaluated with Pinocchio, base from the left
    # sole: pCoM at c + h s e_d, the other coordinate at the centre (1.5e-6 m: construction
    # tolerance 1e-6 plus the model difference), the left sole at rest (1e-9), torso upright
    # (1e-6 rad), joints outside the left leg untouched (exactly: the lifted leg keeps its
    # posture), inside the joint ranges (1e-9 rad)
    syn = build_synergies(ss_setup, "placo", 40)
    kin = JpiTwoStep(ss_setup)
    lo, hi = ss_setup.spec.joint_limits
    others = np.setdiff1d(np.arange(ss_setup.spec.n_joints), ss_setup.synergy_index)
    for table in (syn.x, syn.y):
        assert table.s[0] < -0.5 and table.s[-1] > 0.5
        for s, dq in zip(table.s, table.offsets, strict=True):
            q = ss_setup.q_init + dq
            kin.reset(q)
            poses = kin.poses()
            target = np.zeros(2)
            target[table.axis] = s * ss_setup.polygon.half[table.axis]
            np.testing.assert_allclose(poses.pcom - ss_setup.polygon.center, target, atol=1.5e-6)
            np.testing.assert_allclose(poses.left, ss_setup.left_pose, atol=1e-9)
            np.testing.assert_allclose(poses.upright, ss_setup.upright_rotation, atol=1e-6)
            assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
        assert np.all(table.offsets[:, others] == 0.0)
        assert np.all(table.residuals[:, :2] < 1e-6)  # pCoM and the support sole's drift


def test_single_support_bad_input(setup: SynergySetup, placo_synergies: KinematicSynergies,
                                  ss_setup: SynergySetup) -> None:
    with pytest.raises(ConfigError, match="belongs to the support leg"):
        lifted_posture(setup, setup.q_init, {"left_knee": 1.0})
    with pytest.raises(UnknownNameError, match="right_toe"):
        lifted_posture(setup, setup.q_init, {"right_toe": 1.0})
    # q_init of double support has its pCoM between the feet, 3.9 cm from the left sole
    with pytest.raises(ConfigError, match=r"infeasible single-support posture.*0\.039"):
        single_support_setup(setup, setup.q_init)
    with pytest.raises(ConfigError, match="double-support setup"):
        weight_shift(ss_setup, placo_synergies, LIFT)


def test_keyframe_trajectory_blends_smoothly() -> None:
    # exact at the keyframes (1e-15), the mean halfway (smoothstep(1/2) = 1/2), zero slope at
    # the keyframes (central difference, step 1e-6 s: |slope| < 1e-5), held outside
    times = np.array([0.0, 1.0, 3.0])
    values = np.array([[0.0, 1.0], [2.0, -1.0], [1.0, 0.0]])
    np.testing.assert_allclose(keyframe_trajectory(times, values, times), values, atol=1e-15)
    np.testing.assert_allclose(keyframe_trajectory(times, values, [0.5, 2.0]),
                               [[1.0, 0.0], [1.5, -0.5]], atol=1e-15)
    h = 1e-6
    slope = (keyframe_trajectory(times, values, times[1:2] + h)
             - keyframe_trajectory(times, values, times[1:2] - h)) / (2 * h)
    assert np.max(np.abs(slope)) < 1e-5
    np.testing.assert_array_equal(keyframe_trajectory(times, values, [-1.0, 9.0]),
                                  values[[0, -1]])
    with pytest.raises(ConfigError, match="strictly increasing"):
        keyframe_trajectory([0.0, 0.0], values[:2], 0.0)
    with pytest.raises(ShapeError, match="values"):
        keyframe_trajectory(times, values[:2], 0.0)


def test_joint_motion_overrides_only_its_joints(setup: SynergySetup) -> None:
    # fixed joints at their angles, a moved joint that is also fixed moves relative to its
    # fixed angle, a moved joint that is not fixed is absolute; all other targets pass through
    names = setup.spec.joint_names
    motion = JointMotion(names, LIFT, [0.0, 1.0], {"waist": [0.0, 0.4],
                                                   "right_hip_pitch": [0.0, 0.5]})
    out = motion(1.0, setup.q_init)
    assert out[names.index("waist")] == pytest.approx(0.4, abs=1e-15)
    assert out[names.index("right_hip_pitch")] == pytest.approx(-0.1, abs=1e-15)
    assert out[names.index("right_knee")] == 1.2
    untouched = [i for i, n in enumerate(names)
                 if n not in ("waist", *LIFT)]
    np.testing.assert_array_equal(out[untouched], setup.q_init[untouched])
    with pytest.raises(UnknownNameError, match="elbow_x"):
        JointMotion(names, {}, [0.0], {"elbow_x": [0.0]})
    with pytest.raises(ShapeError, match="waist"):
        JointMotion(names, {}, [0.0, 1.0], {"waist": [0.0]})
