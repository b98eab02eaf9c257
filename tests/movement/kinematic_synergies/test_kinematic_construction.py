"""The table construction of Fig. 6.4 on a stub backend, the look-up, the superposition.

The tests that kill the survivors of the mutation run of ``table.py``, ``two_step.py`` and
``synergies.py`` (docs/mutation/movement_templates_kinematic.md, session 10) without building a
real table: a stub :class:`TwoStepIK` whose pCoM moves on a straight line by at most ``step``
[m] per step 1 (exact on binary fractions, so that the iterations per entry are known in closed
form), with a reachable box (the joint limits of placo) or non-finite joints outside it (a
diverging pseudo-inverse), and a right sole that step 1 pushes off and step 2 puts back.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from exact_message import full

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError, SolverError
from ocskills.movement.synergies.kinematic import (
    JpiTwoStep,
    KinematicSynergies,
    PlacoTwoStep,
    Poses,
    SupportPolygon,
    SynergySetup,
    SynergyTable,
    build_synergies,
    build_table,
    make_backend,
    parameter_grid,
    residuals,
)
from ocskills.movement.synergies.kinematic import synergies as synergies_module

#: A 0.5 m x 0.25 m polygon centred at (0.5, -0.25) (binary fractions: exact arithmetic).
POLYGON = SupportPolygon(np.array([0.5, -0.25]), np.array([0.25, 0.125]))


def translation(x: float, z: float = 0.0) -> np.ndarray:
    """A homogeneous translation by (x, 0, z)."""
    t = np.eye(4)
    t[0, 3], t[2, 3] = x, z
    return t


class StubIK:
    """A straight-line backend: joints 0, 1 of the synergies are ``2 (pCoM - c)`` [rad/m].

    Step 1 moves the pCoM towards the target, clipped to ``reach`` (2, 2) [rows x, y; low,
    high; world m], by at most ``step`` [m] (snapping onto the target within ``step (1 +
    1e-9)``), then adds ``bias`` [m] in x; it pushes the right sole off by the distance moved
    (along x), and step 2 puts it back to ``foot_bias`` [m]. With ``diverge`` a target outside
    ``reach`` makes the joints NaN. ``left_drift`` [m] lifts the left sole (z).
    """

    def __init__(self, setup: SynergySetup, step: float, reach: Any, *, diverge: bool = False,
                 bias: float = 0.0, foot_bias: float = 0.0, left_drift: float = 0.0,
                 foot_step: bool = True) -> None:
        self.setup, self.step, self.reach = setup, step, np.asarray(reach, dtype=float)
        self.diverge, self.bias, self.foot_bias = diverge, bias, foot_bias
        self.left_drift, self.foot_step = left_drift, foot_step
        self.idx = setup.synergy_index[:2]
        self.q = setup.q_init.copy()
        self.drift = 0.0
        self.calls: list[str] = []

    def _pcom(self) -> np.ndarray:
        return np.asarray(self.setup.polygon.center
                          + (self.q[self.idx] - self.setup.q_init[self.idx]) / 2.0)

    def reset(self, q: np.ndarray) -> None:
        self.calls.append("reset")
        self.q, self.drift = np.array(q, dtype=float), 0.0

    def step_pcom(self, target: np.ndarray) -> None:
        self.calls.append("pcom")
        goal = np.clip(target, self.reach[:, 0], self.reach[:, 1])
        if self.diverge and np.any(goal != target):
            self.q[:] = np.nan
            return
        move = goal - self._pcom()
        dist = float(np.linalg.norm(move))
        if dist > self.step * (1 + 1e-9):
            move *= self.step / dist
        self.q[self.idx] += 2.0 * (move + [self.bias, 0.0])
        self.drift = float(np.linalg.norm(move))

    def step_foot(self) -> None:
        if not self.foot_step:
            raise AssertionError("step 2 called in single support")
        self.calls.append("foot")
        self.drift = self.foot_bias

    def poses(self) -> Poses:
        s = self.setup
        left = s.left_pose @ translation(0.0, self.left_drift)
        return Poses(self.q.copy(), self._pcom(), left,
                     s.left_pose @ s.right_in_left @ translation(self.drift), s.upright_rotation,
                     np.eye(4))


@pytest.fixture(scope="module")
def flat(setup: SynergySetup) -> SynergySetup:
    """The HOAP-2 setup on :data:`POLYGON` with ``q_init = 0.25`` everywhere (exact sums)."""
    return replace(setup, polygon=POLYGON, q_init=np.full(setup.spec.n_joints, 0.25))


# reach of the stub in the world [m]: x for s_x in [-0.5, 1], y for s_y in [-1, 1]
REACH = [[0.375, 0.75], [-0.375, -0.125]]


def test_table_walks_both_ways_from_zero_and_stops_at_the_reach(flat: SynergySetup) -> None:
    # K = 4: s = -1, -0.5, 0, 0.5, 1; x entries 0.125 m apart = 4 steps of 1/32 m, y entries
    # 0.0625 m = 2 steps; x stops before s = -1 (outside the reach): every value exact
    stub = StubIK(flat, 1 / 32, REACH)
    table = build_table(flat, stub, 0, 4)
    assert table.axis == 0
    np.testing.assert_array_equal(table.s, [-0.5, 0.0, 0.5, 1.0])
    np.testing.assert_array_equal(table.iterations, [4, 0, 4, 4])
    assert table.iterations.dtype == np.float64 and table.s_range == (-0.5, 1.0)
    expected = np.zeros((4, flat.spec.n_joints))
    expected[:, flat.synergy_index[0]] = 2 * 0.25 * table.s
    np.testing.assert_array_equal(table.offsets, expected)
    np.testing.assert_array_equal(table.pcom, np.stack([0.25 * table.s, np.zeros(4)], axis=1))
    assert table.residuals.shape == (4, 3)
    np.testing.assert_allclose(table.residuals, 0.0, atol=1e-12)
    # each direction starts from q_init: three resets, then step 1 and step 2 alternate
    assert stub.calls.count("reset") == 3 and stub.calls[:3] == ["reset", "reset", "pcom"]
    assert stub.calls[3] == "foot" and stub.calls.count("foot") == stub.calls.count("pcom")
    side = build_table(flat, StubIK(flat, 1 / 32, REACH), 1, 4)
    assert side.axis == 1
    np.testing.assert_array_equal(side.s, [-1.0, -0.5, 0.0, 0.5, 1.0])
    np.testing.assert_array_equal(side.iterations, [2, 2, 0, 2, 2])
    np.testing.assert_array_equal(side.pcom[:, 1], 0.125 * side.s)
    np.testing.assert_array_equal(side.offsets[:, flat.synergy_index[1]], 2 * 0.125 * side.s)


def test_a_diverging_backend_ends_its_direction(flat: SynergySetup) -> None:
    # non-finite joints outside s_y in [-0.5, 0.5] end both directions there (exactly)
    stub = StubIK(flat, 1 / 32, [[0.375, 0.75], [-0.3125, -0.1875]], diverge=True)
    table = build_table(flat, stub, 1, 4)
    np.testing.assert_array_equal(table.s, [-0.5, 0.0, 0.5])
    assert np.all(np.isfinite(table.offsets))


def test_max_iter_and_the_tolerances_bound_an_entry(flat: SynergySetup) -> None:
    # 0.125 m in steps of 0.0025 m: exactly 50 step pairs (the default max_iter) reach s = 0.5,
    # 49 do not (no entry: SolverError with its message); pCoM and foot residuals just under the
    # default tolerances 1e-6 pass, just over them end the direction
    slow = StubIK(flat, 0.0025, [[0.375, 0.625], [-0.375, -0.125]])
    table = build_table(flat, slow, 0, 4)
    np.testing.assert_array_equal(table.s, [-0.5, 0.0, 0.5])
    np.testing.assert_array_equal(table.iterations, [50, 0, 50])
    with pytest.raises(SolverError, match=full(
            "synergy x: not even the first table entry (s = +-0.5) was reached with the feet in "
            "place")):
        build_table(flat, StubIK(flat, 0.0025, REACH), 0, 4, max_iter=49)
    ok = build_table(flat, StubIK(flat, 1 / 32, REACH, bias=0.9e-6, foot_bias=0.9e-6), 1, 4)
    np.testing.assert_array_equal(ok.s, [-1.0, -0.5, 0.0, 0.5, 1.0])
    np.testing.assert_allclose(ok.residuals[1:2, :2], [[0.9e-6, 0.9e-6]], rtol=1e-6)
    for bias, foot in ((1.1e-6, 0.0), (0.0, 1.1e-6)):
        with pytest.raises(SolverError, match=r"^synergy y: not even the first table entry \(s "
                                              r"= \+-0\.5\)"):
            build_table(flat, StubIK(flat, 1 / 32, REACH, bias=bias, foot_bias=foot), 1, 4)
    # looser tolerances accept the same residuals
    loose = build_table(flat, StubIK(flat, 1 / 32, REACH, bias=1.1e-6, foot_bias=1.1e-6), 1, 4,
                        tol=2e-6, foot_tol=2e-6)
    assert loose.s.size == 5
    # a residual exactly at the tolerance is not accepted (strict <): one full step lands at
    # target + 2^-20 m (exact on binary fractions, identity sole poses so that log6 is exact)
    exact = replace(flat, left_pose=np.eye(4), right_in_left=np.eye(4))
    tiny = 2.0 ** -20
    with pytest.raises(SolverError, match=r"^synergy y: not even"):
        build_table(exact, StubIK(exact, 1.0, REACH, bias=tiny), 1, 4, tol=tiny)
    with pytest.raises(SolverError, match=r"^synergy y: not even"):
        build_table(exact, StubIK(exact, 1.0, REACH, foot_bias=tiny), 1, 4, foot_tol=tiny)
    assert build_table(exact, StubIK(exact, 1.0, REACH, bias=tiny), 1, 4, tol=2 * tiny).s.size == 5
    assert build_table(exact, StubIK(exact, 1.0, REACH, foot_bias=tiny), 1, 4,
                       foot_tol=2 * tiny).s.size == 5


def test_single_support_has_no_step_2_and_reports_the_support_sole(flat: SynergySetup) -> None:
    # double_support false: step 2 is never called; the right sole (pushed 1/32 m off) is not
    # checked, the foot residual is the left sole's drift from its rest pose (1e-7 m, rel 1e-6)
    single = replace(flat, double_support=False)
    stub = StubIK(single, 1 / 32, REACH, left_drift=1e-7, foot_step=False)
    table = build_table(single, stub, 0, 4)
    np.testing.assert_array_equal(table.s, [-0.5, 0.0, 0.5, 1.0])
    np.testing.assert_allclose(table.residuals[:, 1], 1e-7, rtol=1e-6)
    with pytest.raises(SolverError, match=r"^synergy x: not even"):
        build_table(single, StubIK(single, 1 / 32, REACH, left_drift=2e-6, foot_step=False), 0, 4)


def test_construction_arguments_in_full(flat: SynergySetup) -> None:
    stub = StubIK(flat, 1 / 32, REACH)
    for axis in (2, -1, "x"):
        with pytest.raises(ConfigError, match=full(f"axis must be 0 (x) or 1 (y), got {axis!r}")):
            build_table(flat, stub, axis, 4)  # type: ignore[arg-type]
    for kwargs, shown in (({"tol": 0.0}, "0.0, 1e-06, 50"),
                          ({"foot_tol": -1.0}, "1e-06, -1.0, 50"),
                          ({"foot_tol": 0.0}, "1e-06, 0.0, 50"),
                          ({"max_iter": 0}, "1e-06, 1e-06, 0")):
        with pytest.raises(ConfigError, match=full(
                f"tolerances must be > 0 and max_iter >= 1, got {shown}")):
            build_table(flat, stub, 0, 4, **kwargs)
    assert build_table(flat, stub, 0, 4, max_iter=4).s.size == 4
    # one full step per entry: max_iter = 1 suffices; the default grid has 80 intervals
    assert build_table(flat, StubIK(flat, 1.0, REACH), 0, 4, max_iter=1).s.size == 4
    whole = build_table(flat, StubIK(flat, 1.0, [[0.25, 0.75], [-0.375, -0.125]]), 0)
    np.testing.assert_array_equal(whole.s, parameter_grid(80))
    for bad in (81, 0, -2, True, 4.0, "4"):
        with pytest.raises(ConfigError, match=full(
                f"table intervals must be an even integer >= 2, got {bad!r}")):
            parameter_grid(bad)  # type: ignore[arg-type]
    np.testing.assert_array_equal(parameter_grid(2), [-1.0, 0.0, 1.0])
    np.testing.assert_array_equal(parameter_grid(4), [-1.0, -0.5, 0.0, 0.5, 1.0])


def test_residuals_of_known_pose_errors(setup: SynergySetup) -> None:
    # right sole off by exp6(xi) in the frame of its rest pose relative to a rotated left sole,
    # torso turned by exp3(w) from a non-identity rest: |pCoM - y'| = 5 (3-4-5), |xi|, |w| (1e-12)
    rest_left = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([0.1, 0.2, 0.0]))
    rest_rel = pin.SE3(pin.exp3(np.array([0.0, 0.05, -0.1])), np.array([0.0, -0.1, 0.01]))
    xi = np.array([0.01, -0.02, 0.03, 0.1, -0.05, 0.2])
    w = np.array([-0.1, 0.2, 0.05])
    rot0 = pin.exp3(np.array([0.3, 0.1, -0.4]))
    right = rest_left.homogeneous @ rest_rel.homogeneous @ pin.exp6(xi).homogeneous
    poses = Poses(np.zeros(3), np.array([1.0, 2.0]), rest_left.homogeneous, right,
                  rot0 @ pin.exp3(w), np.eye(4))
    res = residuals(poses, np.array([4.0, -2.0]), rest_rel.homogeneous, rot0)
    assert res.pcom == 5.0
    assert res.foot == pytest.approx(np.linalg.norm(xi), abs=1e-12)
    assert res.upright == pytest.approx(np.linalg.norm(w), abs=1e-12)


def hand_tables() -> KinematicSynergies:
    """Two tables of 4 uneven entries on 3 joints (binary fractions)."""
    sx = np.array([-0.5, 0.0, 0.25, 1.0])
    ox = np.array([[-1.0, 0.0, 0.5], [0.0, 0.0, 0.0], [0.5, 0.25, 0.0], [2.0, -1.0, 1.0]])
    sy = np.array([-1.0, 0.0, 1.0])
    oy = np.array([[0.0, 0.5, 0.0], [0.0, 0.0, 0.0], [0.0, -0.5, 0.25]])
    tx = SynergyTable(0, sx, ox, np.zeros((4, 2)), np.zeros((4, 3)), np.zeros(4))
    ty = SynergyTable(1, sy, oy, np.zeros((3, 2)), np.zeros((3, 3)), np.zeros(3))
    return KinematicSynergies(np.array([0.25, -0.5, 1.0]), tx, ty, "jpi")


def test_lookup_interpolates_uneven_entries_and_saturates() -> None:
    # linear between neighbours (exact on binary fractions), end entries beyond the reached
    # range, shape (..., n) of the input's shape
    table = hand_tables().x
    np.testing.assert_array_equal(table.lookup(table.s), table.offsets)
    np.testing.assert_array_equal(table.lookup(0.125), [0.25, 0.125, 0.0])
    np.testing.assert_array_equal(table.lookup(0.625), [1.25, -0.375, 0.5])
    np.testing.assert_array_equal(table.lookup(-0.25), [-0.5, 0.0, 0.25])
    np.testing.assert_array_equal(table.lookup(-1.0), table.offsets[0])
    np.testing.assert_array_equal(table.lookup(-0.75), table.offsets[0])
    np.testing.assert_array_equal(table.lookup(1.0), table.offsets[-1])
    out = table.lookup([[0.125, 1.0, -1.0], [0.0, 0.25, -0.25]])
    assert out.shape == (2, 3, 3) and out.dtype == np.float64
    np.testing.assert_array_equal(out[1, 2], [-0.5, 0.0, 0.25])
    assert table.s_range == (-0.5, 1.0)
    # a table reaching only s = 0.5 saturates above it; a one-entry table is constant
    short = replace(table, s=table.s[:3], offsets=table.offsets[:3])
    np.testing.assert_array_equal(short.lookup([0.5, 0.75, 1.0]), [table.offsets[2]] * 3)
    one = replace(table, s=np.array([0.0]), offsets=np.array([[1.0, -2.0, 0.5]]))
    np.testing.assert_array_equal(one.lookup([-1.0, 0.0, 0.5]), [[1.0, -2.0, 0.5]] * 3)
    with pytest.raises(BoundsError, match=full(
            "s must lie in [-1, 1] (the support polygon's borders), got 1.25")):
        table.lookup([0.0, 1.25])


def test_joint_targets_superpose_both_tables() -> None:
    # q_init + dq_x(s_x) + dq_y(s_y) (exact), batched; the reached ranges as (2, 2)
    syn = hand_tables()
    np.testing.assert_array_equal(syn.joint_targets([0.125, 0.5]),
                                  [0.25 + 0.25, -0.5 + 0.125 - 0.25, 1.0 + 0.125])
    np.testing.assert_array_equal(syn.joint_targets([[0.0, 0.0], [1.0, -1.0]]),
                                  [[0.25, -0.5, 1.0], [2.25, -1.0, 2.0]])
    np.testing.assert_array_equal(syn.s_limits, [[-0.5, 1.0], [-1.0, 1.0]])
    for bad, shape in (([0.1, 0.2, 0.3], "(3,)"), (0.5, "()"), ([[0.1], [0.2]], "(2, 1)")):
        with pytest.raises(ShapeError, match=full(f"s must have shape (2,), got shape {shape}")):
            syn.joint_targets(bad)


def test_build_synergies_passes_its_arguments(setup: SynergySetup,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    # one backend for both tables, axes 0 and 1, the grid and tolerances passed through (the
    # defaults 80, 1e-6, 1e-6, 50 and given ones), q_init copied; the backend names
    calls: list[tuple[Any, ...]] = []
    table = hand_tables().x

    def spy(stp: SynergySetup, ik: object, axis: int, intervals: int, **kw: float) -> SynergyTable:
        calls.append((stp, ik, axis, intervals, kw))
        return replace(table, axis=axis)

    monkeypatch.setattr(synergies_module, "build_table", spy)
    syn = build_synergies(setup, "jpi")
    assert [c[2] for c in calls] == [0, 1] and calls[0][1] is calls[1][1]
    assert isinstance(calls[0][1], JpiTwoStep) and calls[0][0] is setup
    assert calls[0][3] == 80 and calls[0][4] == {"tol": 1e-6, "foot_tol": 1e-6, "max_iter": 50}
    assert syn.backend == "jpi" and syn.x.axis == 0 and syn.y.axis == 1
    np.testing.assert_array_equal(syn.q_init, setup.q_init)
    assert syn.q_init is not setup.q_init
    calls.clear()
    placo = build_synergies(setup, intervals=6, tol=1e-3, foot_tol=2e-3, max_iter=7)
    assert placo.backend == "placo" and isinstance(calls[1][1], PlacoTwoStep)
    assert calls[1][3] == 6 and calls[1][4] == {"tol": 1e-3, "foot_tol": 2e-3, "max_iter": 7}
    assert isinstance(make_backend(setup, "jpi"), JpiTwoStep)
    with pytest.raises(ConfigError, match=full("unknown synergy backend 'ik'; valid: placo, jpi")):
        make_backend(setup, "ik")
