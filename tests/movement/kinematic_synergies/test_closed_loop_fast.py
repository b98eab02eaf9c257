"""Fast checks of the closed loop's pieces (thesis Fig. 6.9) without the placo tables.

``feet_cop`` and ``run_balance`` run on a scripted stand-in for the twin (hand-made sensor
forces, tilts and a permuted joint order), so that every number they return has a closed form;
``standing_qpos`` and ``synergy_twin`` run on the HOAP-2 twin in MuJoCo (no simulation step).
"""

from __future__ import annotations

import warnings
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.movement.synergies.kinematic import (
    Gains,
    SynergySetup,
    feet_cop,
    initial_posture,
    run_balance,
    synergy_twin,
)
from ocskills.movement.synergies.kinematic.closed_loop import (
    ARMATURE,
    SERVO_KP,
    SERVO_KV,
    BalanceRun,
    standing_qpos,
)
from ocskills.robots.hoap2 import SYNERGY_POSTURE, hoap2


@pytest.fixture(scope="module")
def robot() -> SynergySetup:
    """The HOAP-2-like robot in its initial posture (10 ms to build)."""
    return initial_posture(hoap2(), SYNERGY_POSTURE)


def _pose(rotvec: list[float], xyz: list[float]) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    pose[:3, 3] = xyz
    return pose


class _Site:
    def __init__(self, xpos: np.ndarray, xmat: np.ndarray) -> None:
        self.xpos, self.xmat = xpos, xmat.reshape(9)


class FakeTwin:
    """A scripted twin: sensor forces, sole pose and torso tilt given per simulation step.

    ``forces(k)`` gives the 3 touch forces [N] and ``tilt(k)`` the torso's tilt [rad] after
    ``k`` steps; ``joint_names`` is the spec's order reversed (the runner must permute).
    """

    def __init__(self, joint_names: tuple[str, ...], dt: float, forces: Any, tilt: Any,
                 sole: np.ndarray, points: np.ndarray) -> None:
        self.joint_names = tuple(reversed(joint_names))
        self.nq = 7 + len(joint_names)
        self.model = SimpleNamespace(opt=SimpleNamespace(timestep=dt),
                                     body=lambda name: SimpleNamespace(id=1))
        names = ("s0", "s1", "s2")
        self.spec = SimpleNamespace(sensors=[SimpleNamespace(kind="touch", name=n)
                                             for n in names]
                                    + [SimpleNamespace(kind="gyro", name="g")])
        self.points = dict(zip(names, points, strict=True))
        self.sole, self.forces, self.tilt = sole, forces, tilt
        self.steps = 0
        self.zz: float | None = None
        self.ctrls: list[np.ndarray] = []
        self.state: np.ndarray | None = None
        self.data = SimpleNamespace(site=self._site, sensor=self._sensor, xmat=np.zeros((2, 9)),
                                    qpos=np.zeros(self.nq))
        self._pose()

    def _site(self, name: str) -> _Site:
        if name in self.points:
            return _Site(self.points[name], np.eye(3))
        if name != "left_sole":
            raise KeyError(f"no site {name!r}")
        return _Site(self.sole[:3, 3], self.sole[:3, :3])

    def _sensor(self, name: str) -> SimpleNamespace:
        return SimpleNamespace(data=[float(self.forces(self.steps)[int(name[1])])])

    def _pose(self) -> None:
        self.data.xmat[1] = Rotation.from_rotvec([self.tilt(self.steps), 0, 0]).as_matrix().ravel()
        if self.zz is not None:  # the entry the tilt is read from, set by hand
            self.data.xmat[1, 8] = self.zz
        self.data.qpos = np.full(self.nq, float(self.steps))

    def neutral(self) -> np.ndarray:
        return np.zeros(self.nq)

    def set_state(self, qpos: np.ndarray) -> None:
        self.state = np.array(qpos)

    def step(self, ctrl: np.ndarray) -> None:
        self.ctrls.append(np.array(ctrl))
        self.steps += 1
        self._pose()


def _sole_setup(sole: np.ndarray, centre: tuple[float, float]) -> Any:
    return SimpleNamespace(left_foot="left_sole", left_pose=sole,
                           polygon=SimpleNamespace(center=np.array(centre)))


SOLE = _pose([0.1, -0.2, 0.7], [0.3, -0.1, 0.05])
POINTS = np.array([[0.31, -0.08, 0.04], [0.25, -0.12, 0.06], [0.35, -0.15, 0.05]])


def _expected_cop(forces: np.ndarray, sole: np.ndarray, rest: np.ndarray,
                  centre: tuple[float, float]) -> np.ndarray:
    # the sensor points in the sole's frame, their force-weighted mean, minus the polygon's
    # centre (at the rest sole's height) in the rest sole's frame
    local = np.array([np.linalg.solve(sole, [*p, 1.0])[:3] for p in POINTS])
    mid = np.linalg.solve(rest, [*centre, rest[2, 3], 1.0])[:3]
    return (forces @ local / forces.sum() - mid)[:2]


def test_balance_run_fell_iff_a_fall_time() -> None:
    empty = np.zeros((0, 2))
    assert not BalanceRun(np.zeros(0), empty, empty, empty, None, empty).fell
    assert BalanceRun(np.zeros(1), empty, empty, empty, 0.0, empty).fell  # fell at t = 0
    assert BalanceRun(np.zeros(0), empty, empty, empty, None, empty).control_time == 0.0


def test_feet_cop_in_the_sole_frame_closed_form() -> None:
    # rotated, shifted sole (rest pose != current pose): CoP of 3 forces in the sole's axes
    # minus the centre, against the homogeneous-matrix solve (round-off 1e-15)
    forces = np.array([2.0, 5.0, 1.0])
    rest = _pose([0.0, 0.05, -0.3], [0.28, -0.09, 0.02])
    twin: Any = FakeTwin(("a",), 0.002, lambda k: forces, lambda k: 0.0, SOLE, POINTS)
    setup = _sole_setup(rest, (0.29, -0.11))
    np.testing.assert_allclose(feet_cop(twin, setup), _expected_cop(forces, SOLE, rest,
                                                                    (0.29, -0.11)), atol=1e-14)


def test_feet_cop_without_force_raises() -> None:
    twin: Any = FakeTwin(("a",), 0.002, lambda k: np.zeros(3), lambda k: 0.0, SOLE, POINTS)
    with pytest.raises(BoundsError, match=r"no contact force \(all forces are 0\)"):
        feet_cop(twin, _sole_setup(SOLE, (0.0, 0.0)))


def test_standing_qpos_puts_the_left_sole_at_rest(robot: SynergySetup) -> None:
    # forward kinematics of the returned qpos: the left sole's site at setup.left_pose (to
    # 1e-12 m / rad: the same tree in pinocchio and MuJoCo), the joints in the twin's order
    twin = synergy_twin(robot)
    q = robot.q_init + 0.05 * np.sin(np.arange(robot.spec.n_joints))
    qpos = standing_qpos(robot, q, twin)
    assert qpos.shape == (twin.nq,)
    twin.data.qpos[:] = qpos
    mujoco.mj_kinematics(twin.model, twin.data)
    site = twin.data.site(robot.left_foot)
    np.testing.assert_allclose(site.xpos, robot.left_pose[:3, 3], atol=1e-12)
    np.testing.assert_allclose(np.asarray(site.xmat).reshape(3, 3), robot.left_pose[:3, :3],
                               atol=1e-12)
    for name in ("left_knee", "right_hip_pitch", "waist"):
        j = twin.model.joint(name)
        assert qpos[j.qposadr[0]] == q[robot.spec.joint_names.index(name)]
    with pytest.raises(ShapeError, match=r"^q must have shape \(25,\), got shape \(24,\)$"):
        standing_qpos(robot, q[:-1], twin)


def test_synergy_twin_servos_and_armature(robot: SynergySetup) -> None:
    twin = synergy_twin(robot, 0.004, servo_kp=120.0, servo_kv=3.0, armature=0.5)
    m = twin.model
    assert m.opt.timestep == 0.004
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], 120.0)
    np.testing.assert_array_equal(m.actuator_biasprm[:, 1:3], [[-120.0, -3.0]] * m.nu)
    np.testing.assert_array_equal(m.dof_armature[:6], 0.0)  # the free flyer has none
    np.testing.assert_array_equal(m.dof_armature[6:], 0.5)
    default = synergy_twin(robot)
    assert default.model.opt.timestep == 0.002
    np.testing.assert_array_equal(default.model.actuator_biasprm[:, 1:3],
                                  [[-SERVO_KP, -SERVO_KV]] * m.nu)
    np.testing.assert_array_equal(default.model.dof_armature[6:], ARMATURE)
    loaded = synergy_twin(robot, loads={"torso": 1.5})
    assert loaded.model.body_subtreemass[0] == pytest.approx(m.body_subtreemass[0] + 1.5,
                                                             abs=1e-12)
    assert synergy_twin(robot, platform=True).model.nbody > m.nbody


class _Synergies:
    """Linear stand-in for the tables: ``q = q_init + s_x a + s_y b`` (n,) [rad]."""

    def __init__(self, q_init: np.ndarray) -> None:
        n = q_init.size
        self.q_init, self.a, self.b = q_init, np.linspace(0.0, 0.1, n), np.linspace(0.05, -0.05, n)

    def joint_targets(self, s: Any) -> np.ndarray:
        return self.q_init + s[0] * self.a + s[1] * self.b


def _syn(robot: SynergySetup) -> Any:
    return _Synergies(robot.q_init)


class _Controller:
    """Records its inputs; ``s`` moves by (0.1, -0.1) per update, targets = the synergies'."""

    def __init__(self, synergies: _Synergies, s0: tuple[float, float]) -> None:
        self.synergies, self.s = synergies, np.array(s0)
        self.inputs: list[tuple[np.ndarray, np.ndarray]] = []
        self.returned: list[np.ndarray] = []

    def update(self, cop: Any, reference: Any) -> np.ndarray:
        self.inputs.append((np.array(cop), np.array(reference)))
        self.s = self.s + np.array([0.1, -0.1])
        self.returned.append(self.synergies.joint_targets(self.s))
        return self.returned[-1]


DT, CONTROL_DT, SETTLE = 0.002, 0.006, 0.01  # 3 substeps per control step, 5 settle steps


def _forces(k: int) -> np.ndarray:
    # no force after 8 and 14 steps (control samples 1 and 3): the last CoP is held
    return np.zeros(3) if k in (8, 14) else np.array([1.0 + k, 2.0, 3.0 + 0.5 * k])


def _twin(robot: SynergySetup, tilt: Any = lambda k: 0.0) -> Any:
    sole = robot.left_pose @ _pose([0.02, -0.01, 0.1], [0.001, 0.002, 0.0])
    return FakeTwin(robot.spec.joint_names, DT, _forces, tilt, sole, POINTS)


def test_run_balance_open_loop_schedule_and_records(robot: SynergySetup) -> None:
    # gains None: the targets stay q(s0) through 5 settle steps and 5 x 3 control substeps, in
    # the twin's (reversed) joint order; samples every control step before its substeps; the
    # perturbation sees t_k + i dt; where no sensor has force the previous CoP is kept (exact)
    syn: Any = _Synergies(robot.q_init)
    twin = _twin(robot)
    seen: list[float] = []
    run = run_balance(twin, robot, syn, 0.03, gains=None, control_dt=CONTROL_DT, s0=(0.3, -0.2),
                      settle=SETTLE, perturb=lambda tw, t: seen.append(t if tw is twin else -1.0))
    q0 = syn.joint_targets([0.3, -0.2])
    assert twin.state is not None
    np.testing.assert_array_equal(twin.state, standing_qpos(robot, q0, twin))
    np.testing.assert_array_equal(twin.state[7:], q0[::-1])  # in the twin's order
    assert len(twin.ctrls) == 5 + 5 * 3
    np.testing.assert_array_equal(np.array(twin.ctrls), np.tile(q0[::-1], (20, 1)))
    np.testing.assert_allclose(run.t, CONTROL_DT * np.arange(5), rtol=0, atol=1e-15)
    np.testing.assert_allclose(seen, [CONTROL_DT * k + DT * i for k in range(5)
                                      for i in range(3)], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(run.qpos, np.repeat(5.0 + 3 * np.arange(5), twin.nq)
                                  .reshape(5, twin.nq))
    cops: list[np.ndarray] = []
    for k in range(5):
        twin.steps = 5 + 3 * k
        cops.append(cops[-1] if k in (1, 3) else feet_cop(twin, robot))
    np.testing.assert_array_equal(run.cop, np.array(cops))
    assert not np.allclose(run.cop[0], run.cop[2], atol=1e-6)  # the forces moved it
    np.testing.assert_array_equal(run.s, np.tile([0.3, -0.2], (5, 1)))
    np.testing.assert_array_equal(run.reference, 0.0)
    assert run.fall_time is None and run.control_time == 0.0


def test_run_balance_cop_held_at_zero_before_any_force(robot: SynergySetup) -> None:
    twin = _twin(robot)
    twin.forces = lambda k: np.zeros(3) if k == 5 else np.ones(3)
    run = run_balance(twin, robot, _syn(robot), 0.012, gains=None,
                      control_dt=CONTROL_DT, settle=SETTLE)
    np.testing.assert_array_equal(run.cop[0], [0.0, 0.0])
    twin.steps = 8
    np.testing.assert_array_equal(run.cop[1], feet_cop(twin, robot))


@pytest.mark.parametrize("fall_body", [None, "shin"])
def test_run_balance_stops_at_the_first_tilt_over_the_limit(
    robot: SynergySetup, fall_body: str | None
) -> None:
    # tilt 0.04 rad per step: 0.2, 0.32, 0.44, 0.56 rad at the samples (steps 5, 8, 11, 14):
    # the fall is the fourth sample (t = 0.018 s), recorded, with no substeps after it; the
    # watched body is setup.upright or fall_body (any other id reads a tilt of pi/2)
    twin = _twin(robot, tilt=lambda k: 0.04 * k)
    watched = fall_body or robot.upright
    twin.model.body = lambda name: SimpleNamespace(id=1 if name == watched else 0)
    run = run_balance(twin, robot, _syn(robot), 0.06, gains=None,
                      control_dt=CONTROL_DT, settle=SETTLE, fall_body=fall_body)
    assert run.fall_time == pytest.approx(3 * CONTROL_DT, abs=1e-15) and run.fell
    assert run.t.size == 4 and len(twin.ctrls) == 5 + 3 * 3
    tilted = _twin(robot, tilt=lambda k: 0.04 * k)
    tilted.model.body = twin.model.body
    tolerant = run_balance(tilted, robot,
                           _syn(robot), 0.06, gains=None, control_dt=CONTROL_DT,
                           settle=SETTLE, fall_tilt=0.6, fall_body=fall_body)
    assert tolerant.fall_time == pytest.approx(4 * CONTROL_DT, abs=1e-15)  # 0.68 rad at 17


def test_run_balance_filter_motion_and_controller(robot: SynergySetup) -> None:
    # a given controller gets the low-pass-filtered CoP y_0 = c_0, y_k = y_{k-1} + a (c_k -
    # y_{k-1}), a = dt / (T + dt), and the reference r(t) = (t, -t); the recorded s is the one
    # before the update; motion(t, q) = q + t is applied to the start posture (t = 0) and to
    # every control step's targets (round-off 1e-15)
    syn: Any = _Synergies(robot.q_init)
    ctrl = _Controller(syn, (0.1, 0.2))
    twin = _twin(robot)
    run = run_balance(twin, robot, syn, 0.03, gains=Gains(1.0, 0.0), control_dt=CONTROL_DT,
                      settle=SETTLE, cop_filter=0.01, controller=ctrl,
                      reference=lambda t: np.array([t, -t]), motion=lambda t, q: q + 10.0 * t)
    alpha = CONTROL_DT / (0.01 + CONTROL_DT)
    filtered = [run.cop[0]]
    for c in run.cop[1:]:
        filtered.append(filtered[-1] + alpha * (c - filtered[-1]))
    np.testing.assert_allclose([i[0] for i in ctrl.inputs], filtered, rtol=0, atol=1e-15)
    np.testing.assert_allclose([i[1] for i in ctrl.inputs], run.reference, rtol=0, atol=0)
    np.testing.assert_allclose(run.reference, np.c_[run.t, -run.t], rtol=0, atol=0)
    np.testing.assert_allclose(run.s, 0.1 * np.arange(5)[:, None] * [1, -1] + [0.1, 0.2],
                               rtol=0, atol=1e-15)
    q0 = syn.joint_targets([0.1, 0.2])
    np.testing.assert_array_equal(np.array(twin.ctrls[:5]), np.tile(q0[::-1], (5, 1)))
    for k in range(5):
        sent = (ctrl.returned[k] + 10.0 * CONTROL_DT * k)[::-1]
        np.testing.assert_allclose(np.array(twin.ctrls[5 + 3 * k: 8 + 3 * k]),
                                   np.tile(sent, (3, 1)), rtol=0, atol=1e-15)
    assert run.control_time >= 0.0
    with pytest.raises(ShapeError,
                       match=r"^reference must have shape \(2,\), got shape \(3,\)$"):
        run_balance(_twin(robot), robot, syn, 0.03, gains=None, control_dt=CONTROL_DT,
                    settle=SETTLE, reference=lambda t: np.zeros(3))


def test_run_balance_default_controller_integrates_the_pd_law(robot: SynergySetup) -> None:
    # without a controller: BalanceController(synergies, gains, control_dt, s0), s_1 = s_0 +
    # dt K_P (r - y_0) (eq. (6.7), no derivative kick at the first step), targets q(s_1)
    syn: Any = _Synergies(robot.q_init)
    twin = _twin(robot)
    ref = np.array([0.01, -0.02])
    run = run_balance(twin, robot, syn, 0.012, gains=Gains(10.0, 0.0), control_dt=CONTROL_DT,
                      s0=(0.2, -0.1), settle=SETTLE, reference=lambda t: ref)
    s1 = np.array([0.2, -0.1]) + CONTROL_DT * 10.0 * (ref - run.cop[0])
    np.testing.assert_allclose(run.s[1], s1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(twin.ctrls[5], syn.joint_targets(s1)[::-1], rtol=0, atol=1e-15)
    assert run.control_time >= 0.0


def test_run_balance_defaults(robot: SynergySetup) -> None:
    # control_dt = 0.008 s (4 substeps of 2 ms), settle = 0.5 s (250 steps), no CoP filter
    # (the controller gets the measured CoP itself), s0 = (0, 0), fall_tilt = 0.5 rad (a tilt
    # of 0.49 rad is no fall, 0.51 rad is)
    syn: Any = _Synergies(robot.q_init)
    ctrl = _Controller(syn, (0.0, 0.0))
    twin = _twin(robot)
    run = run_balance(twin, robot, syn, 0.024, gains=Gains(1.0, 0.0), controller=ctrl)
    assert len(twin.ctrls) == 250 + 3 * 4
    np.testing.assert_allclose(run.t, [0.0, 0.008, 0.016], rtol=0, atol=1e-15)
    np.testing.assert_array_equal([i[0] for i in ctrl.inputs], run.cop)
    assert not np.allclose(run.cop[0], run.cop[1], atol=1e-6)
    plain = run_balance(_twin(robot), robot, syn, 0.008, gains=None)
    np.testing.assert_array_equal(plain.s, [[0.0, 0.0]])
    np.testing.assert_array_equal(plain.qpos, [[250.0] * twin.nq])
    for tilt, fell in ((0.49, False), (0.51, True)):
        run = run_balance(_twin(robot, tilt=lambda k, a=tilt: a), robot, syn, 0.016, gains=None)
        assert run.fell is fell


def test_run_balance_tilt_from_round_off_rotations(robot: SynergySetup) -> None:
    # the tilt is arccos of the upright frame's zz entry clipped to [-1, 1]: an upside-down
    # frame with zz = -1 - 2 ulp falls at once (tilt pi), an upright one with zz = 1 + 1 ulp
    # stands without a NaN (no RuntimeWarning), and a tilt equal to fall_tilt is no fall
    # ("more than fall_tilt")
    syn = _syn(robot)
    down = _twin(robot)
    down.zz = -1.0 - 4.440892098500626e-16
    run = run_balance(down, robot, syn, 0.012, gains=None, control_dt=CONTROL_DT, settle=SETTLE)
    assert run.fall_time == 0.0
    up = _twin(robot)
    up.zz = 1.0 + 2.220446049250313e-16
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        run = run_balance(up, robot, syn, 0.012, gains=None, control_dt=CONTROL_DT,
                          settle=SETTLE)
    assert not run.fell
    edge = _twin(robot)
    edge.zz = 0.5
    run = run_balance(edge, robot, syn, 0.012, gains=None, control_dt=CONTROL_DT,
                      settle=SETTLE, fall_tilt=float(np.arccos(0.5)))
    assert not run.fell and run.t.size == 2


def test_run_balance_control_time_sums_the_updates(robot: SynergySetup,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    # a CPU clock that advances by exactly 1 s per reading: each of the 3 updates is timed
    # as 1 s, so control_time is their sum, 3 s (no timing of the real clock); 0 without control
    from ocskills.movement.synergies.kinematic import closed_loop

    ticks = iter(range(100))
    monkeypatch.setattr(closed_loop.time, "process_time", lambda: float(next(ticks)))
    syn = _syn(robot)
    run = run_balance(_twin(robot), robot, syn, 0.018, gains=Gains(1.0, 0.0),
                      control_dt=CONTROL_DT, settle=SETTLE)
    assert run.control_time == 3.0
    assert run_balance(_twin(robot), robot, syn, 0.018, gains=None, control_dt=CONTROL_DT,
                       settle=SETTLE).control_time == 0.0


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"duration": -0.008}, r"^duration must be finite and >= 0 \[s\], got -0\.008$"),
    ({"duration": np.inf}, r"^duration must be finite and >= 0 \[s\], got inf$"),
    ({"settle": -0.5}, r"^settle must be finite and >= 0 \[s\], got -0\.5$"),
    ({"cop_filter": -0.006}, r"^cop_filter must be finite and >= 0 \[s\], got -0\.006$"),
    ({"cop_filter": np.nan}, r"^cop_filter must be finite and >= 0 \[s\], got nan$"),
    ({"fall_tilt": 0.0}, r"^fall_tilt must be > 0 \[rad\], got 0\.0$"),
    ({"fall_tilt": np.nan}, r"^fall_tilt must be > 0 \[rad\], got nan$"),
])
def test_run_balance_refuses_bad_times_and_tilt_limits(robot: SynergySetup, kwargs: dict[str, Any],
                                                       message: str) -> None:
    # before this check cop_filter = -control_dt raised ZeroDivisionError, a negative settle
    # skipped the settling and a fall_tilt <= 0 fell at the first sample, all silently
    args: dict[str, Any] = {"duration": 0.012, "settle": SETTLE, **kwargs}
    duration = args.pop("duration")
    twin = _twin(robot)
    with pytest.raises(ConfigError, match=message):
        run_balance(twin, robot, _syn(robot), duration, gains=None, control_dt=CONTROL_DT,
                    **args)
    assert twin.ctrls == []  # refused before any step
    # the bounds themselves are valid
    run_balance(_twin(robot), robot, _syn(robot), 0.0, gains=None, control_dt=CONTROL_DT,
                settle=0.0, cop_filter=0.0)
