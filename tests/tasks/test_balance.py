"""Push balancing (ch. 7.5.2, 8.3.2, 10.5.1): push velocities, falls, costs."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.records import Trajectory
from ocskills.core.shapes import FloatArray
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.tasks import make_task, rollout
from ocskills.tasks.balance2 import Balance2Push, balance2_reward_cost
from ocskills.tasks.balance4 import PUSH_LINKS, balance4_cost


def _fd_jacobian(model: PinocchioModel, frame: str, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(q.size):
        dq = np.zeros_like(q)
        dq[i] = h
        cols.append((model.frame_position(frame, q + dq) - model.frame_position(frame, q - dq))
                    / (2 * h))
    return np.stack(cols, axis=1)


def test_balance2_push_is_m_inverse_j_transpose_f() -> None:
    # independent reference: Pinocchio's mass matrix, Jacobian by central differences
    task = make_task("balance2-push")
    pin_model = PinocchioModel.from_spec(task.spec)
    q = np.zeros(2)
    jac = _fd_jacobian(pin_model, "torso_tip", q)
    ref = np.linalg.solve(pin_model.mass_matrix(q), jac.T @ np.array([20.0, 0.0, 0.0]))
    # finite-difference error ~1e-9 on an O(1) Jacobian
    np.testing.assert_allclose(task.push_velocity(20.0), ref, rtol=1e-7, atol=1e-9)
    # a forward push bends the hip forward and the legs backward (ankle-hip strategy)
    assert ref[1] > 0 > ref[0]
    x0 = task.initial_state(np.random.default_rng(0), np.array([20.0]))
    np.testing.assert_allclose(x0, np.concatenate([q, ref]), rtol=1e-7, atol=1e-9)


def test_balance2_push_conserves_momentum_about_the_ankle() -> None:
    # an impulse F at height h changes the angular momentum about the ankle by F h
    task = make_task("balance2-push")
    qd = task.push_velocity(10.0)
    m = task.model.mass_matrix(np.zeros(2))
    # angular momentum about the ankle axis = first row of M qd (ankle coordinate), h = 2 m
    assert (m @ qd)[0] == pytest.approx(10.0 * 2.0, rel=1e-9)


def test_balance2_push_at_the_hip_moves_only_the_ankle_momentum() -> None:
    # the hip reading of ch10-balance2-*: an impulse F at the hip joint (h = 1 m) changes the
    # angular momentum about the ankle by F h and leaves the hip's generalized momentum at 0
    # (the hip point does not move when only the hip rotates: its Jacobian column is zero)
    task = make_task("balance2-push", push_frame="hip")
    qd = task.push_velocity(10.0)
    momentum = task.model.mass_matrix(np.zeros(2)) @ qd
    assert momentum[0] == pytest.approx(10.0 * 1.0, rel=1e-9)
    assert abs(momentum[1]) < 1e-9
    assert qd[0] > 0 > qd[1]  # the legs tip forwards, the torso lags behind (hip extends)


def test_balance2_context_ranges_and_fall() -> None:
    task = make_task("balance2-push")
    rng = np.random.default_rng(0)
    forces = np.array([task.sample_context(rng)[0] for _ in range(200)])
    assert forces.min() >= 0 and forces.max() <= 25 and forces.std() > 5
    fixed = make_task("balance2-push", push=12.5)
    assert fixed.sample_context(rng)[0] == 12.5
    lo, hi = task.joint_ranges
    np.testing.assert_array_equal(lo, [-0.8, -0.1])
    np.testing.assert_array_equal(hi, [0.4, 1.5])
    lo10, hi10 = make_task("balance2-push", ranges="ch10.5.1").joint_ranges
    np.testing.assert_array_equal(lo10, [-0.4, -0.1])
    np.testing.assert_array_equal(hi10, [0.8, 1.6])
    assert task.terminated(np.array([0.0, 1.51, 0.0, 0.0]))
    assert not task.terminated(np.array([0.39, 1.49, 5.0, 5.0]))
    np.testing.assert_array_equal(task.control_bounds[1], [70.0, 500.0])
    with pytest.raises(ConfigError, match=r"ranges must be one of ch7\.5\.2, ch10\.5\.1, got"):
        make_task("balance2-push", ranges="ch99")
    with pytest.raises(ShapeError, match=r"context must have shape \(1,\), got shape \(2,\)"):
        rollout(task, np.zeros((10, 2)), context=[1.0, 2.0])


def test_balance2_extrinsic_cost_of_ch10() -> None:
    task = make_task("balance2-push", push=25.0)
    fall = rollout(task, np.zeros((500, 2)), noise=False)
    assert fall.trajectory.terminated and fall.trajectory.n_steps < 500
    np.testing.assert_allclose(fall.cost, balance2_reward_cost(fall.trajectory), rtol=1e-12)
    t_fall = fall.trajectory.n_steps * 0.01
    assert fall.cost == pytest.approx(2000 * (t_fall - 5) ** 2, rel=1e-12)
    calm = rollout(make_task("balance2-push", push=0.0), np.full((500, 2), 0.0), noise=False)
    assert not calm.trajectory.terminated and calm.cost == 0.0
    # non-zero torques: the control term 0.01 sum |a|^2 of ch. 10.5.1 counts (here it is all of
    # the cost as long as the robot stands), checked against a hand sum
    torques = np.tile([0.3, -0.4], (10, 1))  # |a|^2 = 0.25 per step
    pushed = rollout(make_task("balance2-push", push=0.0, duration=0.1), torques, noise=False)
    assert not pushed.trajectory.terminated
    assert pushed.cost == pytest.approx(0.01 * 0.25 * 10, rel=1e-12)
    assert pushed.cost == pytest.approx(balance2_reward_cost(pushed.trajectory, 0.1), rel=1e-12)
    penalised = make_task("balance2-push", push=25.0, fall_penalty=10000.0)
    assert rollout(penalised, np.zeros((500, 2)), noise=False).cost == pytest.approx(
        fall.cost + 10000.0)
    quad = make_task("balance2-push", push=25.0, cost="ch7.5.2")
    r7 = rollout(quad, np.zeros((500, 2)), noise=False)
    states = r7.trajectory.states[:-1]
    expected = 0.01 * np.sum(states[:, :2] ** 2 + 0.1 * states[:, 2:] ** 2) + 10000.0
    assert r7.cost == pytest.approx(expected, rel=1e-12)


def test_balance4_table_8_6_velocities_for_25_ns() -> None:
    task = make_task("balance4-push")
    x0 = task.initial_state(np.random.default_rng(0))
    # our order: ankle, knee, hip, arm; thesis: ankle +1.2e-2 F, knee -7.4e-2 F,
    # hip +5.1e-2 F, arm -0.4e-2 F
    np.testing.assert_allclose(x0[4:], [0.3, -1.85, 1.275, -0.1], rtol=1e-12)
    np.testing.assert_array_equal(x0[:4], 0.0)
    np.testing.assert_array_equal(task.control_bounds[1], [70.0, 500.0, 500.0, 250.0])
    np.testing.assert_array_equal(task.control_noise_std, [10.0] * 4)
    assert task.horizon == 500


def test_balance4_cost_eq_8_6() -> None:
    task = make_task("balance4-push", arm_target=0.5)
    r = rollout(task, np.zeros((500, 4)), rng=0)
    traj = r.trajectory
    assert traj.terminated
    k = traj.n_steps
    x_ts = traj.states[k - 1]
    x_r = np.array([0, 0, 0, 0.5, 0, 0, 0, 0])
    r_e = np.array([1e3] * 4 + [10.0] * 4)
    expected = (2e3 * ((k - 1) * 0.01 - 5.0) ** 2 + np.sum(r_e * (x_ts - x_r) ** 2)
                + 5e-6 * np.sum(traj.controls**2))
    assert r.cost == pytest.approx(expected, rel=1e-12)
    assert balance4_cost(task, traj) == pytest.approx(expected, rel=1e-12)
    # the step and event costs sum to the same value
    assert traj.total_step_cost == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ConfigError,
                       match=r"arm_target must lie in the arm range \[-0\.6, 3\.0\] rad, got 3\.5"):
        make_task("balance4-push", arm_target=3.5)


def test_balance4_physical_push() -> None:
    task = make_task("balance4-push", push_model="physical")
    assert task.context_dim == 4
    f = task.sample_context(np.random.default_rng(2))
    assert np.linalg.norm(f) == pytest.approx(25.0)
    # reference: impulse-momentum with Pinocchio, each link's CoM Jacobian by central
    # differences of its CoM position (the link's joint frame + com along the link)
    pin_model = PinocchioModel.from_spec(task.spec)
    q = np.random.default_rng(3).uniform(-0.3, 0.3, 4)
    links = {k.name: k for k in task.spec.links}

    def com_position(name: str, qq: np.ndarray) -> np.ndarray:
        a = pin_model.frame_position(name, qq)
        b = pin_model.frame_position(f"{name}_tip", qq)
        return a + links[name].com / links[name].length * (b - a)

    impulse = np.zeros(4)
    for name, fi in zip(PUSH_LINKS, f, strict=True):
        jac = np.stack([(com_position(name, q + h) - com_position(name, q - h)) / 2e-6
                        for h in np.eye(4) * 1e-6], axis=1)
        impulse += jac.T @ np.array([fi, 0.0, 0.0])
    jac_sym = sum(task.com_jacobian_of_link(n, q).T @ np.array([fi, 0.0, 0.0])
                  for n, fi in zip(PUSH_LINKS, f, strict=True))
    # central differences: error ~1e-10 on O(1) Jacobians
    np.testing.assert_allclose(jac_sym, impulse, rtol=1e-7, atol=1e-8)
    # upright: the generalized momentum of the ankle, (M qd)[0], is the angular momentum about
    # the ankle axis; it jumps by the moment of the impulses, -sum f_i (z_i - z_ankle)
    # (axis -y: dx/dq = -(z - z_ankle))
    zero = np.zeros(4)
    qd = task.push_velocity(f)
    heights = [com_position(n, zero)[2] - task.spec.base_height for n in PUSH_LINKS]
    moment = -float(np.dot(f, heights))
    assert (pin_model.mass_matrix(zero) @ qd)[0] == pytest.approx(moment, rel=1e-9)
    x0 = task.initial_state(np.random.default_rng(0), f)
    np.testing.assert_allclose(x0[4:], qd, rtol=1e-12)
    with pytest.raises(ConfigError, match=r"push_range applies to"):
        make_task("balance4-push", push_model="physical", push_range=(0.0, 1.0))
    with pytest.raises(ShapeError, match=r"push must have shape \(4,\), got shape \(2,\)"):
        make_task("balance4-push", push_model="physical", push=(1.0, 2.0))


def test_table_8_6_signs_match_a_physical_push_at_the_trunk() -> None:
    # our angle convention matches Table 8.6: a forward push at the trunk's center of mass gives
    # the table's signs (ankle +, knee -, hip +, arm -); magnitudes differ (other model)
    phys = make_task("balance4-push", push_model="physical").push_velocity(
        np.array([0.0, 0.0, 25.0, 0.0]))
    table = make_task("balance4-push").push_velocity(np.array([25.0]))
    np.testing.assert_array_equal(np.sign(phys), np.sign(table))


def _trajectory(n_steps: int, terminated: bool, n_x: int = 8, n_u: int = 4) -> Trajectory:
    """A hand-made trajectory with distinct states ``x_t = (t + 1) 0.01`` and controls 1."""
    states = np.outer(np.arange(1, n_steps + 2), np.full(n_x, 0.01))
    return Trajectory(states=states, controls=np.ones((n_steps, n_u)), dt=0.01,
                      step_costs=np.zeros(n_steps), terminated=terminated)


def test_balance4_cost_eq_8_6_on_short_and_standing_episodes() -> None:
    task = make_task("balance4-push")

    def by_hand(idx: int, n_steps: int) -> float:
        x = np.full(8, (idx + 1) * 0.01)
        return float(2e3 * (idx * 0.01 - 5.0) ** 2 + 1e3 * 4 * x[0] ** 2 + 10 * 4 * x[0] ** 2
                     + 5e-6 * 4 * n_steps)

    # standing after k steps: x_{t_s} = x_k at t_s = k dt; fallen: x_{k-1} at (k - 1) dt
    for k, terminated, idx in ((3, False, 3), (3, True, 2), (1, True, 0), (0, True, 0)):
        traj = _trajectory(k, terminated)
        assert balance4_cost(task, traj) == pytest.approx(by_hand(idx, k), rel=1e-14), (k, idx)
    assert task.final_cost(np.full(8, 0.02)) == pytest.approx(4040 * 0.02**2, rel=1e-14)


def test_balance2_reward_cost_of_a_standing_episode_uses_the_duration() -> None:
    # not fallen: T_fall = duration (5 s) even if the trajectory is shorter (no fall term)
    traj = _trajectory(3, False, n_x=4, n_u=2)
    assert balance2_reward_cost(traj) == pytest.approx(0.01 * 2 * 3, rel=1e-14)
    fallen = _trajectory(3, True, n_x=4, n_u=2)
    assert balance2_reward_cost(fallen) == pytest.approx(2000 * (0.03 - 5) ** 2 + 0.06,
                                                         rel=1e-14)


def test_balance4_contexts_of_each_push_model() -> None:
    ranged = make_task("balance4-push", push_range=(22.5, 25.0))
    rng = np.random.default_rng(6)
    draws = np.array([ranged.sample_context(rng) for _ in range(30)])
    assert draws.shape == (30, 1) and np.all((draws >= 22.5) & (draws <= 25.0))
    assert draws.std() > 0.4  # U(22.5, 25): std 0.72
    fixed = make_task("balance4-push", push_model="physical", push=(1, 2, 3, 4))
    ctx = fixed.sample_context(rng)
    assert ctx.dtype == np.float64
    np.testing.assert_array_equal(ctx, [1.0, 2.0, 3.0, 4.0])


def test_balance4_shoulder_push_is_m_inverse_j_transpose_f() -> None:
    # independent reference: Pinocchio's mass matrix, the trunk tip's Jacobian by central
    # differences (error ~1e-9 on O(1) entries)
    task = make_task("balance4-push", push_model="shoulder", push=20.0)
    pin_model = PinocchioModel.from_spec(task.spec)
    q = np.zeros(4)
    jac = _fd_jacobian(pin_model, "trunk_tip", q)
    ref = np.linalg.solve(pin_model.mass_matrix(q), jac.T @ np.array([20.0, 0.0, 0.0]))
    np.testing.assert_allclose(task.push_velocity(np.array([20.0])), ref, rtol=1e-7, atol=1e-9)
    x0 = task.initial_state(np.random.default_rng(0))
    np.testing.assert_allclose(x0[4:], ref, rtol=1e-7, atol=1e-9)
    # the ankle's generalized momentum changes by F times the trunk tip's height above the
    # ankle (the sign is the ankle's angle convention)
    height = (pin_model.frame_position("trunk_tip", q) - pin_model.frame_position("shank", q))[2]
    momentum = task.model.mass_matrix(q) @ task.push_velocity(np.array([20.0]))
    assert abs(momentum[0]) == pytest.approx(20.0 * height, rel=1e-9)


def test_a_scalar_push_may_be_a_numpy_number_but_not_a_bool() -> None:
    # defect found by the mutation triage: balance4 refused np.int64 / np.float32 pushes
    # ("needs a scalar push F [N s], got 20") and both tasks took True for a 1 N s push
    for push in (np.int64(20), np.float32(20.0), 20):
        b4 = make_task("balance4-push", push=push)
        np.testing.assert_array_equal(b4.sample_context(np.random.default_rng(0)), [20.0])
        b2 = make_task("balance2-push", push=push)
        np.testing.assert_array_equal(b2.sample_context(np.random.default_rng(0)), [20.0])
    for bad in (True, np.nan, "20"):
        with pytest.raises(ConfigError, match=r"^push_model='table' needs a scalar push F "
                                              r"\[N s\], got "):
            make_task("balance4-push", push=bad)
        with pytest.raises(ConfigError, match=rf"^push must be a finite number \[N s\] or None, "
                                              rf"got {re.escape(repr(bad))}$"):
            make_task("balance2-push", push=bad)


def test_balance2_quadratic_step_cost_of_ch7_by_hand() -> None:
    task = make_task("balance2-push", cost="ch7.5.2", c1=2.0, c2=0.5, velocity_weight=0.3)
    x, u = np.array([0.1, -0.2, 0.5, 1.5]), np.array([3.0, -4.0])
    state = 0.1**2 + 0.2**2 + 0.3 * (0.5**2 + 1.5**2)
    assert task.step_cost(x, u, 7) == pytest.approx(0.01 * (2.0 * state + 0.5 * 25.0), rel=1e-14)
    assert make_task("balance2-push").step_cost(x, u, 7) == pytest.approx(0.01 * 25.0, rel=1e-14)


def test_balance4_unknown_push_model_lists_the_models() -> None:
    with pytest.raises(ConfigError, match=r"^push_model must be one of table, shoulder, physical, "
                                          r"got 'bogus'$"):
        make_task("balance4-push", push_model="bogus")


def test_balance4_options_are_validated() -> None:
    with pytest.raises(ConfigError, match=r"^push_range applies to push_model='table' or "
                                          r"'shoulder' only, not 'physical'$"):
        make_task("balance4-push", push_model="physical", push_range=(1.0, 2.0))
    with pytest.raises(ConfigError, match=r"^push_range must be finite with lower <= upper, "
                                          r"got \(2\.0, 1\.0\)$"):
        make_task("balance4-push", push_range=(2.0, 1.0))
    for key in ("push_norm", "fall_weight", "angle_weight", "velocity_weight",
                "control_weight", "noise_std"):
        with pytest.raises(ConfigError, match=rf"^balance4-push: {key} must be >= 0, got -1\.0$"):
            make_task("balance4-push", **{key: -1.0})
    for edge in (-0.6, 3.0):  # the arm range of Table 8.6 is closed
        assert make_task("balance4-push", arm_target=edge).reference_state[3] == edge
    with pytest.raises(ConfigError, match=r"^duration \(0\.505 s\) must be a positive multiple "
                                          r"of dt \(0\.01 s\)$"):
        make_task("balance4-push", duration=0.505)


def test_balance2_options_are_validated() -> None:
    with pytest.raises(ConfigError, match=r"^cost must be one of ch10\.5\.1, ch7\.5\.2, "
                                          r"got 'ch8'$"):
        make_task("balance2-push", cost="ch8")
    for key in ("c1", "c2", "velocity_weight", "noise_std"):
        with pytest.raises(ConfigError, match=rf"^balance2-push: {key} must be >= 0, got -1\.0$"):
            make_task("balance2-push", **{key: -1.0})
    with pytest.raises(ConfigError, match=r"^unknown push frame 'head'; frames: base, legs, "
                                          r"legs_tip, torso, torso_tip, ankle, legs_tip_fixed, "
                                          r"hip, torso_tip_fixed$"):
        make_task("balance2-push", push_frame="head")


@dataclass(eq=False)
class _NoContext(Balance2Push):
    def sample_context(self, rng: np.random.Generator) -> FloatArray:
        return None  # type: ignore[return-value]


def test_push_balance_start_draws_its_context_from_the_generator() -> None:
    task = make_task("balance2-push")
    x0 = task.initial_state(np.random.default_rng(9))
    push = task.sample_context(np.random.default_rng(9))
    assert 0.0 < push[0] < 25.0
    np.testing.assert_array_equal(x0, task.initial_state(np.random.default_rng(0), push))
    with pytest.raises(ConfigError, match=r"^task 'balance2-push' needs a push context$"):
        _NoContext().initial_state(np.random.default_rng(0))


def test_push_state_adds_the_velocity_jump_at_any_state() -> None:
    from ocskills.tasks.push import push_state, push_velocity_jump

    task = make_task("balance2-push")
    x = np.array([0.1, -0.2, 0.3, 0.4])
    out = push_state(task.model, x, "torso_tip", [15.0, 0.0, 0.0])
    jump = push_velocity_jump(task.model, x[:2], "torso_tip", [15.0, 0.0, 0.0])
    np.testing.assert_array_equal(out[:2], x[:2])
    np.testing.assert_allclose(out[2:], x[2:] + jump, rtol=1e-14)
    assert np.all(np.abs(jump) > 1e-3)
    # from upright rest it is the task's start after a 15 N s push
    np.testing.assert_allclose(push_state(task.model, np.zeros(4), "torso_tip", [15.0, 0, 0]),
                               task.initial_state(np.random.default_rng(0), np.array([15.0])),
                               rtol=1e-14, atol=1e-15)
    with pytest.raises(ShapeError, match=r"^x must have shape \(4,\), got shape \(2,\)$"):
        push_state(task.model, np.zeros(2), "torso_tip", [15.0, 0, 0])
