"""Single support, the placo backend and the table cache on tables of 4 intervals, fast.

The tests that kill the survivors of the mutation run of ``single_support.py``,
``placo_ik.py``, ``cache.py`` and ``setup.py`` (docs/mutation/movement_templates_kinematic.md,
session 10): the weight shift's fixed point (thesis Sec. 6.4.2) on JPI tables of 4 intervals,
its two failure messages, the SS-KS setup's fields, placo's poses and steps against the
pseudo-inverse's, and the cache key's dependence on each input.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from exact_message import full

from ocskills.core.exceptions import ConfigError, ShapeError, SolverError, UnknownNameError
from ocskills.core.io import atomic_write_npz
from ocskills.movement.synergies.kinematic import (
    JpiTwoStep,
    KinematicSynergies,
    PlacoTwoStep,
    SynergySetup,
    SynergyTable,
    build_synergies,
    cache_dir,
    cached_synergies,
    chain_joints,
    initial_posture,
    pcom_of_postures,
    placo_ik,
    residuals,
)
from ocskills.movement.synergies.kinematic import cache as cache_module
from ocskills.movement.synergies.kinematic.cache import cache_key
from ocskills.movement.synergies.kinematic.single_support import (
    lifted_posture,
    single_support_setup,
    weight_shift,
)
from ocskills.robots.hoap2 import SYNERGY_POSTURE

#: The right leg lifted by 2.6 cm (knee 1.2 rad), as in the ch6-single-support budgets.
LIFT = {"right_hip_pitch": -0.6, "right_knee": 1.2, "right_ankle_pitch": -0.6}


@pytest.fixture(scope="module")
def jpi4(setup: SynergySetup) -> KinematicSynergies:
    """JPI tables of 4 intervals (0.05 s)."""
    return build_synergies(setup, "jpi", 4)


def test_lifted_posture_sets_only_the_named_joints(setup: SynergySetup) -> None:
    names = setup.spec.joint_names
    q = lifted_posture(setup, setup.q_init, {"right_knee": 1, "waist": -0.25})
    expected = setup.q_init.copy()
    expected[names.index("right_knee")], expected[names.index("waist")] = 1.0, -0.25
    np.testing.assert_array_equal(q, expected)
    assert q is not setup.q_init and setup.q_init[names.index("waist")] == 0.0
    support = list(chain_joints(setup.spec, "left_sole"))
    with pytest.raises(ConfigError, match=full(
            f"joint 'left_knee' belongs to the support leg {support}; the lifted posture may set "
            "only the other joints")):
        lifted_posture(setup, setup.q_init, {"left_knee": 1.0})
    with pytest.raises(UnknownNameError, match=r"^unknown joint 'tail'; valid joint names: "
                                               r"left_ankle_pitch, "):
        lifted_posture(setup, setup.q_init, {"tail": 1.0})
    with pytest.raises(ShapeError, match=full("q must have shape (25,), got shape (24,)")):
        lifted_posture(setup, setup.q_init[1:], {})


def test_weight_shift_fixed_point(setup: SynergySetup, jpi4: KinematicSynergies) -> None:
    # s <- s + (y* - f(q(s))) / h from s = 0: the posture is q(s0) with the lift (exactly), its
    # pCoM within tol of the left sole's centre (default 1e-7 m; 1e-3 m stops earlier, with an
    # error between 1e-7 and 1e-3); too few steps: the last error in the message (1 step: the
    # 3.9 cm from the centre of the polygon to the left sole)
    s0, q = weight_shift(setup, jpi4, LIFT)
    np.testing.assert_array_equal(q, lifted_posture(setup, jpi4.joint_targets(s0), LIFT))
    target = setup.left_pose[:2, 3] - setup.polygon.center
    assert np.linalg.norm(pcom_of_postures(setup, q[None])[0] - target) < 1e-7
    assert 0.4 < s0[1] < 0.7 and abs(s0[0]) < 0.1
    s1, q1 = weight_shift(setup, jpi4, LIFT, tol=1e-3)
    err = np.linalg.norm(pcom_of_postures(setup, q1[None])[0] - target)
    assert 1e-7 < err < 1e-3 and not np.array_equal(s1, s0)
    with pytest.raises(SolverError, match=full(
            "weight shift did not converge in 1 steps (pCoM error 0.039 m)")):
        weight_shift(setup, jpi4, LIFT, max_iter=1)
    # tol = 0 would never be met (it ran the 50 steps before session 10); max_iter = 0 raised
    # UnboundLocalError
    for bad in (0.0, -1e-3, np.nan, np.inf, "1e-3"):
        with pytest.raises(ConfigError, match=full(
                f"weight_shift's tol must be a positive finite distance [m], got {bad!r}")):
            weight_shift(setup, jpi4, LIFT, tol=bad)  # type: ignore[arg-type]
    for bad_n in (0, -2, 1.5, True):
        with pytest.raises(ConfigError, match=full(
                f"weight_shift's max_iter must be a positive integer, got {bad_n!r}")):
            weight_shift(setup, jpi4, LIFT, max_iter=bad_n)  # type: ignore[arg-type]
    # a polygon centred 1 cm forward: the same physical target, the left sole's centre (1e-7 m)
    moved = replace(setup, polygon=setup.polygon._replace(
        center=setup.polygon.center + [0.01, 0.0]))
    _, qm = weight_shift(moved, jpi4, LIFT)
    pm = pcom_of_postures(moved, qm[None])[0] + moved.polygon.center
    np.testing.assert_allclose(pm, setup.left_pose[:2, 3], atol=1e-7)


def test_weight_shift_outside_the_range_and_in_single_support(setup: SynergySetup,
                                                             jpi4: KinematicSynergies) -> None:
    # tables without offsets cannot move the pCoM: s_y grows by 0.039 / 0.0715 = 0.545 per
    # step and leaves [-1, 1] at the second step (named in the message)
    n = setup.spec.n_joints
    flat = SynergyTable(0, np.array([-1.0, 1.0]), np.zeros((2, n)), np.zeros((2, 2)),
                        np.zeros((2, 3)), np.zeros(2))
    still = KinematicSynergies(setup.q_init, flat, replace(flat, axis=1), "jpi")
    with pytest.raises(SolverError, match=r"^weight shift: the pCoM cannot reach the left sole's "
                                          r"centre within the synergies' range \(s = \[.*, "
                                          r"1\.09\d*\]\)$"):
        weight_shift(setup, still, LIFT)
    with pytest.raises(ConfigError, match=full("weight_shift needs the double-support setup")):
        weight_shift(replace(setup, double_support=False), jpi4, LIFT)


def test_single_support_setup_fields(setup: SynergySetup, jpi4: KinematicSynergies) -> None:
    # at the weight-shifted posture: q_init, base, sole poses and torso as JpiTwoStep reports
    # them (exactly), the left sole's 9.5 x 6.5 cm polygon around its frame (1e-12 m), the left
    # leg under the synergies, no step 2; its tables of 4 intervals reach [-1, 1] both ways
    _, q = weight_shift(setup, jpi4, LIFT)
    ss = single_support_setup(setup, q)
    kin = JpiTwoStep(setup)
    kin.reset(q)
    p = kin.poses()
    np.testing.assert_array_equal(ss.q_init, p.q)
    np.testing.assert_array_equal(ss.base_pose, p.base)
    np.testing.assert_array_equal(ss.left_pose, p.left)
    np.testing.assert_array_equal(ss.right_in_left, np.linalg.inv(p.left) @ p.right)
    np.testing.assert_array_equal(ss.upright_rotation, p.upright)
    np.testing.assert_allclose(ss.polygon.half, [0.0475, 0.0325], atol=1e-12)
    np.testing.assert_allclose(ss.polygon.center, setup.left_pose[:2, 3], atol=1e-12)
    assert ss.synergy_joints == chain_joints(setup.spec, "left_sole") and ss.right_joints == ()
    assert ss.double_support is False and ss.spec is setup.spec
    with pytest.raises(ShapeError, match=full("q must have shape (25,), got shape (24,)")):
        single_support_setup(setup, q[1:])
    assert (ss.left_foot, ss.right_foot, ss.upright) == (setup.left_foot, setup.right_foot,
                                                          setup.upright)
    with pytest.raises(ConfigError, match=full(
            "infeasible single-support posture: its pCoM is 0.039 m from the centre of the "
            "support sole (tolerance 1e-06 m)")):
        single_support_setup(setup, setup.q_init)
    assert single_support_setup(setup, setup.q_init, tol=0.04).polygon.half[1] == \
        pytest.approx(0.0325, abs=1e-12)


def test_placo_backend_against_the_pseudo_inverse(setup: SynergySetup,
                                                  jpi4: KinematicSynergies) -> None:
    # the same poses as Pinocchio at the same joints (1e-9: two models of one URDF); Phi_x of
    # 4 intervals equal to the JPI one where no limit is active (1e-5 rad: the regularization
    # 1e-6 and the soft tasks), Phi_y stopped at the hip-roll limit (s in [-0.5, 0.5]); one
    # QP step of each kind cuts the pCoM / foot error quadratically; a failing QP -> SolverError
    q = setup.q_init.copy()
    q[setup.synergy_index] += np.random.default_rng(7).uniform(-0.03, 0.03, 12)
    placo, kin = PlacoTwoStep(setup), JpiTwoStep(setup)
    placo.reset(q)
    kin.reset(q)
    for a, b in zip(placo.poses(), kin.poses(), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9)
    syn = build_synergies(setup, "placo", 4)
    np.testing.assert_allclose(syn.x.offsets, jpi4.x.offsets, atol=1e-5)
    np.testing.assert_array_equal(syn.y.s, [-0.5, 0.0, 0.5])
    target = setup.polygon.center + np.array([0.005, -0.005])
    before = residuals(placo.poses(), target, setup.right_in_left, setup.upright_rotation)
    placo.step_pcom(target)
    mid = residuals(placo.poses(), target, setup.right_in_left, setup.upright_rotation)
    placo.step_foot()
    after = residuals(placo.poses(), target, setup.right_in_left, setup.upright_rotation)
    assert before.pcom > 5e-3 and mid.pcom < 10 * (before.pcom + before.upright) ** 2
    assert mid.foot > 1e-3 and after.foot < 10 * mid.foot ** 2

    class Failing:
        def solve(self, apply: bool) -> None:
            raise RuntimeError("boom")

    with pytest.raises(SolverError, match=full("placo's kinematics QP failed: boom")):
        placo._solve(Failing())
    assert placo_ik.REGULARIZATION == 1e-6


def test_cache_key_and_folder(setup: SynergySetup, tmp_path: Path,
                              monkeypatch: pytest.MonkeyPatch) -> None:
    # the key changes with every input of the construction (robot, q_init, backend, grid,
    # tolerances, frames; in single support also its joints and polygon), not otherwise; the
    # folder from OCSKILLS_CACHE or ~/.cache/ocskills; a file with another key is rebuilt
    def key(stp: SynergySetup = setup, backend: str = "jpi", intervals: int = 4,
            tol: float = 1e-6, foot_tol: float = 1e-6, max_iter: int = 50) -> str:
        return cache_key(stp, backend, intervals, tol, foot_tol, max_iter)

    base = key()
    assert base == key(replace(setup)) and len(base) == 64
    q = setup.q_init.copy()
    q[0] += 1e-3
    others = {key(replace(setup, q_init=q)), key(backend="placo"), key(intervals=6),
              key(tol=2e-6), key(foot_tol=2e-6), key(max_iter=51),
              key(replace(setup, upright="waist_link")), key(replace(setup, right_foot="x")),
              key(replace(setup, left_foot="x"))}
    assert len(others) == 9 and base not in others
    single = replace(setup, double_support=False)
    moved = single.polygon._replace(center=single.polygon.center + 1e-3)
    wider = single.polygon._replace(half=single.polygon.half * 2)
    legs = replace(single, synergy_joints=single.synergy_joints[:6])
    assert len({base, key(single), key(replace(single, polygon=moved)),
                key(replace(single, polygon=wider)), key(legs)}) == 5
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c" / "synergies"
    monkeypatch.delenv("OCSKILLS_CACHE")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "ocskills" / "synergies"
    monkeypatch.setenv("OCSKILLS_CACHE", str(tmp_path / "c"))
    built = cached_synergies(setup, "jpi", 4, tol=1e-5, max_iter=20)
    path = tmp_path / "c" / "synergies" / (f"{setup.spec.name}-jpi-4-"
                                           f"{key(tol=1e-5, max_iter=20)[:16]}.npz")
    assert path.is_file() and built.backend == "jpi"
    with np.load(path) as data:
        np.testing.assert_array_equal(data["y_offsets"], built.y.offsets)
        np.testing.assert_array_equal(data["x_iterations"], built.x.iterations)
    read = cached_synergies(setup, "jpi", 4, tol=1e-5, max_iter=20)
    for a, b in ((built.x, read.x), (built.y, read.y)):
        assert a.axis == b.axis
        for f in ("s", "offsets", "pcom", "residuals", "iterations"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert read.backend == "jpi"
    np.testing.assert_array_equal(read.q_init, setup.q_init)
    # a file at the path with another key is rebuilt (and overwritten)
    atomic_write_npz(path, key=np.array("other"),
                     **{f"{a}_{f}": np.zeros(1) for a in "xy" for f in cache_module.FIELDS})
    calls: list[int] = []

    def counting(*args: object, **kwargs: object) -> KinematicSynergies:
        calls.append(1)
        return build_synergies(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(cache_module, "build_synergies", counting)
    again = cached_synergies(setup, "jpi", 4, tol=1e-5, max_iter=20)
    assert calls == [1]
    np.testing.assert_array_equal(again.x.offsets, built.x.offsets)
    with np.load(path) as data:
        assert str(data["key"]) == key(tol=1e-5, max_iter=20)


def test_initial_posture_boundaries_and_messages(setup: SynergySetup) -> None:
    # the torso kept upright by the pCoM shift (1e-9 rad); joints exactly at their limits
    # accepted; a right sole 5.9e-7 m higher (under FLAT_TOL = 1e-6) accepted, the base from the
    # left sole (on z = 0 to 1e-12 m); the right leg lifted 2.6 cm refused (message in full);
    # four sole corners suffice (the left sole's: its 9.5 x 6.5 cm polygon), three do not; a
    # frame that is not a body may be the upright one
    np.testing.assert_allclose(setup.upright_rotation, np.eye(3), atol=1e-9)
    spec = setup.spec
    lo, hi = spec.joint_limits
    i = spec.joint_names.index("neck_yaw")
    for value in (float(lo[i]), float(hi[i])):
        assert initial_posture(spec, {**SYNERGY_POSTURE, "neck_yaw": value}).q_init[i] == value
    raised = {**SYNERGY_POSTURE, "right_hip_pitch": -0.3 - 1e-5, "right_knee": 0.6 + 2e-5,
              "right_ankle_pitch": -0.3 - 1e-5}
    kin = JpiTwoStep(initial_posture(spec, raised))
    p = kin.poses()
    assert abs(p.left[2, 3]) < 1e-12 and 1e-7 < p.right[2, 3] < 1e-6
    with pytest.raises(ConfigError, match=r"^infeasible initial posture: the soles are not flat "
                                          r"on a common floor \(tilt \S+, height difference "
                                          r"0\.026 m\); the synergies need both feet flat and "
                                          r"level$"):
        initial_posture(spec, {**SYNERGY_POSTURE, **LIFT})
    four = replace(spec, sensors=(), frames=tuple(
        f for f in spec.frames if not f.name.startswith("right_sole_")))
    np.testing.assert_allclose(initial_posture(four, SYNERGY_POSTURE).polygon.half,
                               [0.0475, 0.0325], atol=1e-12)
    three = replace(four, frames=tuple(f for f in four.frames
                                       if f.name != "left_sole_front_left"))
    with pytest.raises(ConfigError, match=full(
            "the support polygon needs the sole corner frames '{foot}_*' of ['left_sole', "
            "'right_sole']; found ['left_sole_front_right', 'left_sole_back_left', "
            "'left_sole_back_right']")):
        initial_posture(three, SYNERGY_POSTURE)
    top = initial_posture(spec, SYNERGY_POSTURE, upright="torso_top")
    assert top.upright == "torso_top"
    np.testing.assert_allclose(top.upright_rotation, np.eye(3), atol=1e-9)
    # the returned base and right sole are those of the posture (Pinocchio, 1e-9)
    p = JpiTwoStep(top).poses()
    np.testing.assert_allclose(top.base_pose, p.base, atol=1e-9)
    np.testing.assert_allclose(top.right_in_left, np.linalg.inv(p.left) @ p.right, atol=1e-9)
    joints = top.joints(top.q_init)
    assert list(joints) == list(spec.joint_names) and joints["left_knee"] == top.q_init[
        spec.joint_names.index("left_knee")]
    n = len(spec.joint_names)  # zip(strict=True)'s bare ValueError before session 10
    with pytest.raises(ShapeError, match=rf"^q must have shape \({n},\), got shape \(3,\)$"):
        top.joints(top.q_init[:3])
    with pytest.raises(UnknownNameError, match=r"^unknown frame 'chest'; valid frame names: "
                                               r"left_hand_tip, left_sole, "):
        initial_posture(spec, SYNERGY_POSTURE, upright="chest")


def test_cached_synergies_defaults_reach_the_builder(setup: SynergySetup, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    # the defaults (placo, 80 intervals, 1e-6, 1e-6, 50) and given values are those built and
    # named in the file (a spy builder returning hand-made tables)
    calls: list[tuple[object, ...]] = []
    n = setup.spec.n_joints
    table = SynergyTable(0, np.array([-1.0, 1.0]), np.ones((2, n)), np.zeros((2, 2)),
                         np.zeros((2, 3)), np.zeros(2))

    def spy(stp: SynergySetup, backend: str, intervals: int, **kw: float) -> KinematicSynergies:
        calls.append((stp, backend, intervals, kw))
        return KinematicSynergies(stp.q_init.copy(), table, replace(table, axis=1), backend)

    monkeypatch.setattr(cache_module, "build_synergies", spy)
    cached_synergies(setup, folder=tmp_path)
    assert calls == [(setup, "placo", 80, {"tol": 1e-6, "foot_tol": 1e-6, "max_iter": 50})]
    key = cache_key(setup, "placo", 80, 1e-6, 1e-6, 50)
    assert (tmp_path / f"{setup.spec.name}-placo-80-{key[:16]}.npz").is_file()
    cached_synergies(setup, "jpi", 6, tol=1e-4, foot_tol=2e-4, max_iter=9, folder=tmp_path)
    assert calls[1] == (setup, "jpi", 6, {"tol": 1e-4, "foot_tol": 2e-4, "max_iter": 9})
