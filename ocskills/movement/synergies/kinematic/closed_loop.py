r"""The closed loop in MuJoCo (thesis Fig. 6.9): sole sensors -> CoP -> PD -> synergies -> servos.

Every control step (``control_dt``, 8 ms) the CoP is measured from the 8 touch sensors
(:func:`feet_cop`: in the left sole's frame, relative to the polygon's centre, so that it
stays the CoP on the feet when the support tilts), :class:`~ocskills.movement.synergies.
kinematic.balance.BalanceController` turns its error into joint targets, and the twin runs
``control_dt / dt`` steps (2 ms each) with those targets at its position servos. Without
control the targets stay at the start posture. The robot is first held at its start posture
for ``settle`` seconds (the contacts build up; time 0 is the end of it). A
``perturb(twin, t)`` hook runs before every simulation step (platform motion, forces on the
torso). The robot counts as fallen when its upright frame (or ``fall_body``) tilts by more than
``fall_tilt``. A ``motion(t, targets)`` hook moves joints outside the synergies (an internal
perturbation, e.g. the kick of :mod:`~ocskills.movement.synergies.kinematic.joint_motion`); a
``controller`` other than the synergies' (the online JPI loop of :mod:`~ocskills.movement.
synergies.kinematic.online_jpi`) may replace :class:`BalanceController`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import NamedTuple, Protocol

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.synergies.kinematic.balance import BalanceController, Gains
from ocskills.movement.synergies.kinematic.jpi_ik import JpiTwoStep
from ocskills.movement.synergies.kinematic.setup import SynergySetup
from ocskills.movement.synergies.kinematic.synergies import KinematicSynergies
from ocskills.sim.foot_pressure import center_of_pressure, foot_pressure
from ocskills.sim.loads import add_load
from ocskills.sim.stepping import control_substeps
from ocskills.sim.surfboard import add_platform
from ocskills.sim.tree_build import build_tree_mjspec
from ocskills.sim.tree_twin import TreeTwin

#: A CoP reference (2,) [m, relative to the polygon's centre] as a function of time [s].
Reference = Callable[[float], FloatArray]
#: Called before every simulation step with the twin and the time [s].
Perturbation = Callable[[TreeTwin, float], None]
#: Maps the time [s] and the controller's joint targets (n,) to the targets sent (n,) [rad].
Motion = Callable[[float, FloatArray], FloatArray]


class CopController(Protocol):
    """A balance controller: CoP in, joint targets out, with its synergy parameters ``s``."""

    s: FloatArray

    def update(self, cop: ArrayLike, reference: ArrayLike) -> FloatArray:
        """One control step: joint targets (n,) [rad] for the CoP and reference (2,) [m]."""

#: Servo gains of the twin [Nm/rad], [Nm s/rad] (implicitfast integration) and the rotor
#: inertia reflected through the servo gears (armature) [kg m^2] of every joint.
SERVO_KP, SERVO_KV, ARMATURE = 300.0, 5.0, 0.02


class BalanceRun(NamedTuple):
    """A closed-loop (or open-loop) run, sampled at the control steps.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times [s].
    cop : ndarray, shape (T, 2)
        Measured CoP relative to the polygon's centre [m] (the last one held while no sensor
        carries a force).
    reference : ndarray, shape (T, 2)
        CoP reference [m].
    s : ndarray, shape (T, 2)
        Synergy parameters.
    fall_time : float or None
        Time [s] of the fall, ``None`` if the robot stayed up.
    qpos : ndarray, shape (T, nq)
        The twin's ``qpos`` at the control steps.
    control_time : float
        CPU time [s] of the process spent in the controller's updates (0 without control).
    """

    t: FloatArray
    cop: FloatArray
    reference: FloatArray
    s: FloatArray
    fall_time: float | None
    qpos: FloatArray
    control_time: float = 0.0

    @property
    def fell(self) -> bool:
        """Whether the robot fell."""
        return self.fall_time is not None


def standing_qpos(setup: SynergySetup, q: ArrayLike, twin: TreeTwin) -> FloatArray:
    """MuJoCo ``qpos`` (nq,) of joints ``q`` (n,) [rad] with the left sole at its rest pose."""
    kin = JpiTwoStep(setup)
    kin.reset(check_array("q", q, (setup.spec.n_joints,)))
    base = kin.poses().base
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(base[:3, :3]).reshape(9))
    qpos = twin.neutral()
    qpos[:3] = base[:3, 3]
    qpos[3:7] = quat
    order = [setup.spec.joint_names.index(n) for n in twin.joint_names]
    qpos[7:] = np.asarray(q)[order]
    return qpos


def feet_cop(twin: TreeTwin, setup: SynergySetup) -> FloatArray:
    """CoP (2,) [m] of the touch sensors in the left sole's axes, relative to the polygon's centre.

    The sensor positions are expressed in the left sole's current frame and the polygon's
    centre in the left sole's frame at rest; on a level floor with the left sole at rest this is
    the world CoP minus the centre.

    Raises
    ------
    BoundsError
        If no sensor carries a force.
    """
    pressure = foot_pressure(twin)
    site = twin.data.site(setup.left_foot)
    rot = np.asarray(site.xmat).reshape(3, 3)
    local = (pressure.points - np.asarray(site.xpos)) @ rot
    left = setup.left_pose
    centre = left[:3, :3].T @ (np.array([*setup.polygon.center, left[2, 3]]) - left[:3, 3])
    return center_of_pressure(local, pressure.forces) - centre[:2]


def synergy_twin(setup: SynergySetup, dt: float = 0.002, *, servo_kp: float = SERVO_KP,
                 servo_kv: float = SERVO_KV, armature: float = ARMATURE,
                 platform: bool = False, loads: Mapping[str, float] | None = None) -> TreeTwin:
    """The robot's twin with position servos and geared-servo armature on every joint.

    Parameters
    ----------
    setup : SynergySetup
        The robot.
    dt : float
        Simulation step [s].
    servo_kp, servo_kv : float
        Servo gains [Nm/rad], [Nm s/rad].
    armature : float
        Reflected rotor inertia [kg m^2] added to every joint (``dof_armature``), >= 0.
    platform : bool
        Stand the robot on the tilting platform of :mod:`ocskills.sim.surfboard`.
    loads : mapping of str to float, optional
        Masses [kg] carried at these bodies or frames (:func:`~ocskills.sim.loads.add_load`,
        MuJoCo only: the synergies do not know them).
    """
    mjspec = build_tree_mjspec(setup.spec, dt, "implicitfast", servo_kp=servo_kp,
                               servo_kv=servo_kv)
    if platform:
        add_platform(mjspec)
    for body, mass in (loads or {}).items():
        add_load(mjspec, body, mass)
    twin = TreeTwin(setup.spec, mjspec)
    twin.model.dof_armature[6:] = float(armature)
    return twin


def _check_run_arguments(duration: float, settle: float, cop_filter: float,
                         fall_tilt: float) -> None:
    """Refuse a negative or non-finite time [s] or a tilt limit [rad] <= 0 of :func:`run_balance`.

    Raises
    ------
    ConfigError
        Naming the argument, its value and the valid range.
    """
    for name, value in (("duration", duration), ("settle", settle), ("cop_filter", cop_filter)):
        if not (np.isfinite(value) and value >= 0.0):
            raise ConfigError(f"{name} must be finite and >= 0 [s], got {value}")
    if not fall_tilt > 0.0:
        raise ConfigError(f"fall_tilt must be > 0 [rad], got {fall_tilt}")


def run_balance(
    twin: TreeTwin,
    setup: SynergySetup,
    synergies: KinematicSynergies,
    duration: float,
    *,
    gains: Gains | None,
    reference: Reference | None = None,
    control_dt: float = 0.008,
    s0: ArrayLike = (0.0, 0.0),
    perturb: Perturbation | None = None,
    fall_tilt: float = 0.5,
    settle: float = 0.5,
    cop_filter: float = 0.0,
    motion: Motion | None = None,
    controller: CopController | None = None,
    fall_body: str | None = None,
) -> BalanceRun:
    """Stand the robot at ``q(s0)`` and run the loop for ``duration`` [s].

    Parameters
    ----------
    twin : TreeTwin
        The robot's twin with position servos (:func:`synergy_twin`); reset here.
    setup, synergies
        The robot's synergy setup and its synergies.
    duration : float
        Simulated time [s].
    gains : Gains or None
        PD gains; ``None`` runs without balance control (targets held at ``q(s0)``).
    reference : callable, optional
        CoP reference ``t -> (2,)`` [m]; the polygon's centre by default.
    control_dt : float
        Control step [s], a whole multiple of the twin's step.
    s0 : array_like, shape (2,)
        Start parameters.
    perturb : callable, optional
        ``perturb(twin, t)`` before each simulation step.
    fall_tilt : float
        Tilt [rad] of the upright frame that counts as a fall.
    settle : float
        Time [s] the start posture is held before the run (not recorded, not perturbed).
    cop_filter : float
        Time constant [s] of a first-order low-pass filter on the measured CoP before the
        controller (0: none), ``y <- y + dt / (T + dt) (y_meas - y)``.
    motion : callable, optional
        ``motion(t, targets) -> targets`` applied to the joint targets at every control step
        (and to the start posture at ``t = 0``).
    controller : CopController, optional
        Used instead of the synergies' :class:`BalanceController` (with ``gains`` not ``None``);
        its ``s`` at the start gives the start posture ``q(s)`` of ``synergies``.
    fall_body : str, optional
        Body whose tilt is watched instead of ``setup.upright``.

    Raises
    ------
    ConfigError
        If ``duration``, ``settle`` or ``cop_filter`` is negative or not finite, or
        ``fall_tilt`` is not > 0.
    """
    _check_run_arguments(duration, settle, cop_filter, fall_tilt)
    substeps = control_substeps(control_dt, float(twin.model.opt.timestep))
    ref: Reference = reference if reference is not None else (lambda t: np.zeros(2))
    if controller is None:
        controller = BalanceController(synergies, gains or Gains(0.0, 0.0), control_dt, s0)
    move: Motion = motion if motion is not None else (lambda t, q: q)
    order = [setup.spec.joint_names.index(n) for n in twin.joint_names]
    q0 = move(0.0, synergies.joint_targets(controller.s))
    twin.set_state(standing_qpos(setup, q0, twin))
    for _ in range(int(round(settle / float(twin.model.opt.timestep)))):
        twin.step(q0[order])
    upright = int(twin.model.body(fall_body or setup.upright).id)
    steps = int(round(duration / control_dt))
    ts: list[float] = []
    cops: list[FloatArray] = []
    refs: list[FloatArray] = []
    ss: list[FloatArray] = []
    states: list[FloatArray] = []
    targets = q0
    fall_time: float | None = None
    alpha = control_dt / (cop_filter + control_dt)
    spent = 0.0
    filtered = np.zeros(2)
    for k in range(steps):
        t = k * control_dt
        y_ref = check_array("reference", ref(t), (2,))
        try:
            cop = feet_cop(twin, setup)
        except BoundsError:  # no sole force at this instant: keep the last measurement
            cop = cops[-1] if cops else np.zeros(2)
        tilt = float(np.arccos(np.clip(twin.data.xmat[upright][8], -1.0, 1.0)))
        ts.append(t)
        cops.append(cop)
        refs.append(y_ref)
        ss.append(controller.s.copy())
        states.append(np.array(twin.data.qpos))
        if tilt > fall_tilt:
            fall_time = t
            break
        filtered = cop if k == 0 else filtered + alpha * (cop - filtered)
        if gains is not None:
            start = time.process_time()
            targets = controller.update(filtered, y_ref)
            spent += time.process_time() - start
        ctrl = move(t, targets)[order]
        for i in range(substeps):
            if perturb is not None:
                perturb(twin, t + i * float(twin.model.opt.timestep))
            twin.step(ctrl)
    return BalanceRun(np.array(ts), np.array(cops).reshape(-1, 2),
                      np.array(refs).reshape(-1, 2), np.array(ss).reshape(-1, 2), fall_time,
                      np.array(states).reshape(-1, twin.nq), spent)
