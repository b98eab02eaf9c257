"""The JPI steps, the static analysis, the CoP references and the online JPI loop, fast.

The tests that kill the survivors of the mutation run of ``jpi_ik.py``, ``analysis.py``,
``references.py`` and ``online_jpi.py`` (docs/mutation/movement_templates_kinematic.md, session
10): the poses against a second, independent Pinocchio evaluation; the Newton steps' quadratic
convergence (thesis Fig. 6.4, full pseudo-inverse steps); the superposition map entry by entry;
R^2 against the squared correlation; hand-computed points of the rounded rectangle; each message
in full. The HOAP-2 setup only (no table is built except one of 4 intervals).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from exact_message import full

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.movement.synergies.kinematic import (
    Gains,
    JpiTwoStep,
    SynergySetup,
    build_synergies,
    pcom_of_postures,
    r_squared,
    residuals,
    superposition_map,
)
from ocskills.movement.synergies.kinematic.online_jpi import OnlineJpiController
from ocskills.movement.synergies.kinematic.references import figure_eight, rounded_rectangle
from ocskills.numeric.pinocchio_model import PinocchioModel


def perturbed(setup: SynergySetup, seed: int, scale: float, joints: np.ndarray) -> np.ndarray:
    """``q_init`` with uniform noise in +-``scale`` [rad] on ``joints`` (seeded)."""
    q = setup.q_init.copy()
    q[joints] += np.random.default_rng(seed).uniform(-scale, scale, joints.size)
    return q


def test_poses_against_an_independent_evaluation(setup: SynergySetup) -> None:
    # every joint moved (seed 1, +-0.1 rad): the sole, torso and CoM of a second Pinocchio
    # model at the reported base and joints are the reported ones (1e-12), the left sole at
    # its rest pose (1e-12), the joints as set (exactly); at q_init the base is the setup's
    # (placo's model, 1e-9)
    kin = JpiTwoStep(setup)
    q = perturbed(setup, 1, 0.1, np.arange(setup.spec.n_joints))
    kin.reset(q)
    poses = kin.poses()
    np.testing.assert_array_equal(poses.q, q)
    np.testing.assert_allclose(poses.left, setup.left_pose, atol=1e-12)
    ref = PinocchioModel.from_spec(setup.spec)
    model, data = ref.model, ref.data
    qf = pin.neutral(model)
    qf[:7] = pin.SE3ToXYZQUAT(pin.SE3(poses.base[:3, :3], poses.base[:3, 3]))
    for name, value in zip(setup.spec.joint_names, q, strict=True):
        qf[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, qf)
    frame = {f: data.oMf[model.getFrameId(f)] for f in ("left_sole", "right_sole", "torso")}
    np.testing.assert_allclose(frame["left_sole"].homogeneous, poses.left, atol=1e-12)
    np.testing.assert_allclose(frame["right_sole"].homogeneous, poses.right, atol=1e-12)
    np.testing.assert_allclose(frame["torso"].rotation, poses.upright, atol=1e-12)
    np.testing.assert_allclose(pin.centerOfMass(model, data, qf)[:2], poses.pcom, atol=1e-12)
    kin.reset(setup.q_init)
    np.testing.assert_allclose(kin.poses().base, setup.base_pose, atol=1e-9)


def test_step_2_is_a_newton_step_of_the_right_leg(setup: SynergySetup) -> None:
    # right leg off by +-0.05 rad (seed 2): one full pseudo-inverse step cuts the foot residual
    # quadratically (e1 < e0^2), moves the right-leg joints only (the others exactly kept),
    # three steps bring it to the round-off floor (1e-10; 2.4e-12 measured); the left sole
    # stays at rest (1e-12)
    kin = JpiTwoStep(setup)
    names = setup.spec.joint_names
    right = np.array([names.index(j) for j in setup.right_joints])
    kin.reset(perturbed(setup, 2, 0.05, right))

    def foot() -> float:
        p = kin.poses()
        return residuals(p, p.pcom, setup.right_in_left, setup.upright_rotation).foot

    e0, q0 = foot(), kin.poses().q
    kin.step_foot()
    e1, q1 = foot(), kin.poses().q
    assert 1e-3 < e0 and e1 < e0 ** 2
    others = np.setdiff1d(np.arange(len(names)), right)
    np.testing.assert_array_equal(q1[others], q0[others])
    kin.step_foot()
    kin.step_foot()
    assert foot() < 1e-10
    np.testing.assert_allclose(kin.poses().left, setup.left_pose, atol=1e-12)


def test_step_1_is_a_newton_step_of_pcom_and_torso(setup: SynergySetup) -> None:
    # legs off by +-0.03 rad (seed 3, torso tilted), target 1 cm forward and 1 cm sideways:
    # one step cuts the pCoM error and the tilt quadratically (each < 10 (e0 + tilt0)^2), moves
    # the synergy joints only; six steps bring both to 1e-12
    kin = JpiTwoStep(setup)
    kin.reset(perturbed(setup, 3, 0.03, setup.synergy_index))
    target = setup.polygon.center + np.array([0.01, -0.01])

    def errors() -> tuple[float, float]:
        r = residuals(kin.poses(), target, setup.right_in_left, setup.upright_rotation)
        return r.pcom, r.upright

    e0, t0 = errors()
    q0 = kin.poses().q
    kin.step_pcom(target)
    e1, t1 = errors()
    assert e0 > 5e-3 and t0 > 1e-2
    assert e1 < 10 * (e0 + t0) ** 2 and t1 < 10 * (e0 + t0) ** 2
    others = np.setdiff1d(np.arange(setup.spec.n_joints), setup.synergy_index)
    np.testing.assert_array_equal(kin.poses().q[others], q0[others])
    for _ in range(5):
        kin.step_pcom(target)
    e6, t6 = errors()
    assert e6 < 1e-12 and t6 < 1e-12


def test_pcom_of_postures_and_r_squared(setup: SynergySetup) -> None:
    # rows relative to the polygon's centre, as JpiTwoStep reports them (exactly); q_init's
    # pCoM at the centre (1e-9 m); R^2 of a line fit = squared correlation (1e-12)
    qs = np.stack([setup.q_init, perturbed(setup, 4, 0.05, setup.synergy_index),
                   perturbed(setup, 5, 0.05, setup.synergy_index)])
    out = pcom_of_postures(setup, qs)
    kin = JpiTwoStep(setup)
    for row, q in zip(out[1:], qs[1:], strict=True):
        kin.reset(q)
        np.testing.assert_array_equal(row, kin.poses().pcom - setup.polygon.center)
    np.testing.assert_allclose(out[0], 0.0, atol=1e-9)
    assert np.all(np.abs(out[1:]) > 1e-4)
    with pytest.raises(ShapeError, match=full("q must have shape (any, 25), got shape (25,)")):
        pcom_of_postures(setup, setup.q_init)
    x = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    y = np.array([0.5, 1.0, 3.0, 2.5, 6.0])
    assert r_squared(x, y) == pytest.approx(np.corrcoef(x, y)[0, 1] ** 2, abs=1e-12)
    assert r_squared(x, 3 * x - 2) == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ShapeError, match=full("y must have shape (any,), got shape (1, 5)")):
        r_squared(x, y[None])
    with pytest.raises(ShapeError, match=full("x must have shape (any,), got shape (1, 5)")):
        r_squared(x[None], y)


def test_superposition_map_entry_by_entry(setup: SynergySetup) -> None:
    # Fig. 6.8 on jpi tables of 4 intervals, a 3 x 2 grid: actual = pCoM of the superposed
    # posture, ideal = (f_x of the x offset alone, f_y of the y offset alone), deviation their
    # distance (each 1e-15: the same evaluations)
    syn = build_synergies(setup, "jpi", 4)
    sx, sy = np.array([-0.5, 0.25, 1.0]), np.array([0.75, -1.0])
    m = superposition_map(setup, syn, sx, sy)
    np.testing.assert_array_equal(m.sx, sx)
    np.testing.assert_array_equal(m.sy, sy)
    assert m.actual.shape == (3, 2, 2) and m.deviation.shape == (3, 2)
    kin = JpiTwoStep(setup)

    def pcom(q: np.ndarray) -> np.ndarray:
        kin.reset(q)
        return np.asarray(kin.poses().pcom - setup.polygon.center)

    for i, a in enumerate(sx):
        fx = pcom(setup.q_init + syn.x.lookup(a))[0]
        for j, b in enumerate(sy):
            fy = pcom(setup.q_init + syn.y.lookup(b))[1]
            act = pcom(syn.joint_targets([a, b]))
            np.testing.assert_allclose(m.actual[i, j], act, atol=1e-15)
            np.testing.assert_allclose(m.ideal[i, j], [fx, fy], atol=1e-15)
            assert m.deviation[i, j] == pytest.approx(np.linalg.norm(act - [fx, fy]), abs=1e-15)
    assert np.all(m.deviation > 1e-6)
    with pytest.raises(ShapeError, match=full("sy must have shape (any,), got shape (1, 2)")):
        superposition_map(setup, syn, sx, sy[None])
    with pytest.raises(ShapeError, match=full("sx must have shape (any,), got shape (1, 3)")):
        superposition_map(setup, syn, sx[None], sy)


def test_rounded_rectangle_at_hand_computed_points() -> None:
    # a = 0.03, b = 0.05, r = 0.01: one point inside each of the 9 segments at its arc length
    # (1e-15 m), a phase taken modulo 1, the output shape of a 2-D phase, the messages in full
    a, b, r = 0.03, 0.05, 0.01
    sx, sy, quarter = a - r, b - r, np.pi * r / 2
    total = 4 * sx + 4 * sy + 2 * np.pi * r
    c45 = r * np.sqrt(0.5)
    points = [  # (arc length, point)
        (sy / 2, (a, sy / 2)), (sy + quarter / 2, (sx + c45, sy + c45)),
        (sy + quarter + sx / 2, (sx / 2, b)),
        (sy + 2 * sx + 1.5 * quarter, (-sx - c45, sy + c45)),
        (sy + 2 * sx + 2 * quarter + sy / 2, (-a, sy / 2)),
        (3 * sy + 2 * sx + 2.5 * quarter, (-sx - c45, -sy - c45)),
        (3 * sy + 2 * sx + 3 * quarter + sx / 2, (-sx / 2, -b)),
        (3 * sy + 4 * sx + 3.5 * quarter, (sx + c45, -sy - c45)),
        (3 * sy + 4 * sx + 4 * quarter + sy / 2, (a, -sy / 2)),
    ]
    phase = np.array([s for s, _ in points]) / total
    np.testing.assert_allclose(rounded_rectangle(phase, [a, b], r), [p for _, p in points],
                               atol=1e-15)
    np.testing.assert_allclose(rounded_rectangle(phase + 1.0, [a, b], r),
                               rounded_rectangle(phase - 2.0, [a, b], r), atol=1e-15)
    # the last ulp of a lap: on this square the arc length rounds onto the end of the last
    # segment (searchsorted gives 9; the index is clipped to 8): the start point (1e-15 m)
    np.testing.assert_allclose(rounded_rectangle(np.nextafter(1.0, 0.0), [0.03, 0.03], 0.01),
                               [0.03, 0.0], atol=1e-15)
    grid = rounded_rectangle(np.zeros((2, 3)), [a, b], r)
    assert grid.shape == (2, 3, 2)
    np.testing.assert_allclose(grid, np.broadcast_to([a, 0.0], (2, 3, 2)), atol=1e-15)
    np.testing.assert_array_equal(rounded_rectangle([0.3, 0.7], [0.0, 0.0], 0.0), np.zeros((2, 2)))
    np.testing.assert_allclose(rounded_rectangle(0.5, [0.02, 0.01], 0.01), [-0.02, 0.0],
                               atol=1e-15)
    for half, radius in (([-0.01, 0.02], 0.0), ([0.02, -0.01], 0.0), ([0.02, 0.01], -0.001),
                         ([0.02, 0.01], 0.015)):
        with pytest.raises(BoundsError, match=full(
                "rounded rectangle: half sides must be >= 0 and the corner radius in [0, "
                f"min(half)], got half {half}, radius {radius}")):
            rounded_rectangle(0.0, half, radius)
    with pytest.raises(ShapeError, match=full("half must have shape (2,), got shape (3,)")):
        rounded_rectangle(0.0, [0.1, 0.1, 0.1], 0.0)


def test_figure_eight_shape_and_message() -> None:
    # A_x sin(4 pi phi), A_y sin(2 pi phi) on a 2-D phase grid (1e-15)
    phase = np.array([[0.0625, 0.375], [0.625, 0.875]])
    out = figure_eight(phase, [0.5, 0.25])
    assert out.shape == (2, 2, 2)
    np.testing.assert_allclose(out[..., 0], 0.5 * np.sin(4 * np.pi * phase), atol=1e-15)
    np.testing.assert_allclose(out[..., 1], 0.25 * np.sin(2 * np.pi * phase), atol=1e-15)
    with pytest.raises(ShapeError, match=full("amplitude must have shape (2,), got shape (1,)")):
        figure_eight(0.0, [1.0])


class FootSpy(JpiTwoStep):
    """JpiTwoStep recording its calls."""

    def __init__(self, setup: SynergySetup) -> None:
        self.calls: list[str] = []
        super().__init__(setup)

    def step_pcom(self, target: np.ndarray) -> None:
        self.calls.append("pcom")
        super().step_pcom(target)

    def step_foot(self) -> None:
        self.calls.append("foot")
        super().step_foot()


def test_online_targets_are_the_steps_from_the_last_command(setup: SynergySetup) -> None:
    # iterations = 2: two step pairs towards c + h s from q0 (exactly those of a second
    # backend); in single support step 2 is skipped; the messages in full
    q0 = perturbed(setup, 6, 0.02, setup.synergy_index)
    ctrl = OnlineJpiController(setup, FootSpy(setup), Gains(50.0, 0.0), 0.008, q0,
                               iterations=2)
    assert ctrl.iterations == 2 and ctrl.setup is setup
    q = ctrl.targets([0.25, -0.5])
    ref = JpiTwoStep(setup)
    ref.reset(q0)
    for _ in range(2):
        ref.step_pcom(setup.polygon.target([0.25, -0.5]))
        ref.step_foot()
    np.testing.assert_array_equal(q, ref.poses().q)
    assert q.dtype == np.float64
    spy = ctrl.backend
    assert isinstance(spy, FootSpy) and spy.calls == ["pcom", "foot"] * 2
    single = SynergySetup(**{**setup.__dict__, "double_support": False})
    lone = OnlineJpiController(single, FootSpy(single), Gains(50.0, 0.0), 0.008, q0)
    lone.targets([0.0, 0.0])
    assert isinstance(lone.backend, FootSpy) and lone.backend.calls == ["pcom"]
    for bad in (0, True, 1.5):
        with pytest.raises(ConfigError, match=full(
                f"iterations per control step must be an int >= 1, got {bad!r}")):
            OnlineJpiController(setup, ref, Gains(50.0, 0.0), 0.008, q0,
                                iterations=bad)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=full("q0 must have shape (25,), got shape (24,)")):
        OnlineJpiController(setup, ref, Gains(50.0, 0.0), 0.008, q0[1:])
