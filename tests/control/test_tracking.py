"""PD and inverse dynamics tracking controllers (ch. 5.2.6, eq. (5.1))."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.tracking.controllers import (
    DesiredTrajectory,
    InverseDynamicsPolicy,
    PDPolicy,
    acceleration_weight,
    inverse_dynamics_torque,
)
from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import robot_spec
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.symbolic.model import SymbolicModel


def _dp_spec() -> PlanarChainSpec:
    """A double pendulum with random (seeded) link lengths and masses."""
    rng = np.random.default_rng(7)
    spec = robot_spec("double_pendulum")
    return spec.with_parameters(lengths=rng.uniform(0.5, 1.5, 2), masses=rng.uniform(0.5, 2.0, 2))


@pytest.fixture(scope="module")
def double_pendulum() -> SymbolicModel:
    return SymbolicModel.from_spec(_dp_spec())


@pytest.fixture(scope="module")
def acrobot() -> SymbolicModel:
    return SymbolicModel.from_spec(robot_spec("acrobot"))


def _trajectory(n_q: int, T: int, dt: float, seed: int = 0) -> DesiredTrajectory:
    rng = np.random.default_rng(seed)
    t = np.arange(T + 1)[:, None] * dt
    a, w, p = rng.uniform(0.2, 0.6, n_q), rng.uniform(1.0, 3.0, n_q), rng.uniform(0, 3, n_q)
    y = a * np.sin(w * t + p)
    return DesiredTrajectory(y, a * w * np.cos(w * t + p), -a * w**2 * np.sin(w * t + p))


def test_pd_policy_is_the_linear_law_on_actuated_joints() -> None:
    rng = np.random.default_rng(1)
    traj = _trajectory(2, 10, 0.01)
    pol = PDPolicy(traj, k_pos=[30.0], k_vel=[3.0], actuated=[1])
    for t in (0, 4, 10, 25):  # t > T holds the last row
        x = rng.normal(size=4)
        y, yd, _ = traj.at(t)
        expected = 30.0 * (y[1] - x[1]) + 3.0 * (yd[1] - x[3])
        np.testing.assert_allclose(pol.act(x, t), [expected], rtol=1e-14, atol=1e-14)
    # the passive joint's error has no influence
    x = rng.normal(size=4)
    x2 = x.copy()
    x2[[0, 2]] += 1.0
    np.testing.assert_allclose(pol.act(x, 3), pol.act(x2, 3), atol=1e-14)


def test_pd_policy_full_gain_matrices_and_clipping() -> None:
    rng = np.random.default_rng(2)
    traj = _trajectory(2, 5, 0.01)
    Kp, Kd = rng.normal(size=(2, 2)), rng.normal(size=(2, 2))
    pol = PDPolicy(traj, Kp, Kd)
    x = rng.normal(size=4)
    y, yd, _ = traj.at(2)
    np.testing.assert_allclose(pol.act(x, 2), Kp @ (y - x[:2]) + Kd @ (yd - x[2:]), atol=1e-14)
    raw = PDPolicy(traj, 1e4, 1e3).act(x, 2)
    clipped = PDPolicy(traj, 1e4, 1e3, u_low=-1.0, u_high=[2.0, 3.0]).act(x, 2)
    assert np.any((raw < -1.0) | (raw > [2.0, 3.0]))  # the bounds matter here
    np.testing.assert_array_equal(clipped, np.clip(raw, -1.0, [2.0, 3.0]))  # exact clip


@pytest.mark.parametrize("use_pinocchio", [False, True])
def test_inverse_dynamics_realises_the_desired_acceleration(
    double_pendulum: SymbolicModel, use_pinocchio: bool
) -> None:
    ctrl_model: SymbolicModel | PinocchioModel
    # eq. (5.1) with the exact model: forward dynamics of u_t gives qdd = z_t (1e-9 abs)
    rng = np.random.default_rng(3)
    model = double_pendulum
    ctrl_model = PinocchioModel.from_spec(_dp_spec()) if use_pinocchio else model
    traj = _trajectory(2, 20, 0.01)
    pol = InverseDynamicsPolicy(ctrl_model, traj, k_pos=[25.0, 16.0], k_vel=[10.0, 8.0])
    for t in range(0, 20, 5):
        x = rng.normal(size=4)
        z = pol.desired_acceleration(x, t)
        y, yd, ydd = traj.at(t)
        assert ydd is not None
        np.testing.assert_allclose(
            z, [25.0, 16.0] * (y - x[:2]) + [10.0, 8.0] * (yd - x[2:]) + ydd, atol=1e-14
        )
        u = pol.act(x, t)
        qdd = model.forward_dynamics(x[:2], x[2:], model.actuation_matrix @ u)
        np.testing.assert_allclose(qdd, z, atol=1e-9)


def _final_tracking_error(model: SymbolicModel, dt: float) -> float:
    T = int(round(2.0 / dt))
    dyn = model.discrete(dt, "rk4")
    traj = _trajectory(2, T, dt, seed=4)
    pol = InverseDynamicsPolicy(model, traj, k_pos=36.0, k_vel=12.0)
    x = np.concatenate([traj.y[0] + 0.2, traj.yd[0]])
    for t in range(T):
        x = dyn.step(x, pol.act(x, t))
    return float(np.max(np.abs(x[:2] - traj.y[T])))


def test_inverse_dynamics_tracking_converges_on_the_model(double_pendulum: SymbolicModel) -> None:
    # With the exact model the closed loop is e'' + k_vel e' + k_pos e = 0 (critically damped,
    # omega = 6 rad/s): the 0.2 rad initial error decays to 0.2 * 13 * exp(-12) = 2e-5 rad in
    # 2 s. What remains is the zero-order hold of the torque over a control step, O(dt): the
    # final error is < 1e-2 rad and halves (ratio 2 +- 0.2) when dt halves.
    e_coarse = _final_tracking_error(double_pendulum, 0.01)
    e_fine = _final_tracking_error(double_pendulum, 0.005)
    assert e_coarse < 1e-2
    assert 1.8 < e_coarse / e_fine < 2.2


def test_underactuated_inverse_dynamics_is_least_squares(acrobot: SymbolicModel) -> None:
    # with S (2 x 1) the law minimizes ||M^-1 (S u - n) - z||_W^2: normal equations hold (1e-10)
    rng = np.random.default_rng(5)
    S = acrobot.actuation_matrix
    for _ in range(3):
        q, qd, z = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        M, n = acrobot.mass_matrix(q), acrobot.bias(q, qd)
        W = np.diag(rng.uniform(0.5, 2.0, 2))
        u = inverse_dynamics_torque(M, n, z, S, W)
        A = np.linalg.solve(M, S)
        grad = A.T @ W @ (A @ u - np.linalg.solve(M, n) - z)
        np.testing.assert_allclose(grad, 0.0, atol=1e-10)
    # a fully actuated S reduces to eq. (5.1) exactly
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    n = np.array([0.5, -1.0])
    z = np.array([1.0, 2.0])
    np.testing.assert_allclose(inverse_dynamics_torque(M, n, z), M @ z + n, atol=1e-14)


def test_desired_trajectory_from_positions() -> None:
    # central differences are exact for a quadratic (1e-9)
    dt = 0.1
    t = np.arange(11)[:, None] * dt
    y = np.hstack([3.0 * t**2 + t, -t**2])
    traj = DesiredTrajectory.from_positions(y, dt)
    np.testing.assert_allclose(traj.yd, np.hstack([6.0 * t + 1, -2 * t]), atol=1e-9)
    assert traj.ydd is not None
    np.testing.assert_allclose(traj.ydd, np.tile([6.0, -2.0], (11, 1)), atol=1e-9)
    assert traj.horizon == 10 and traj.n_q == 2
    with pytest.raises(ConfigError,
                       match=r"y needs at least 3 rows \(time steps\) to differentiate, got 2"):
        DesiredTrajectory.from_positions(y[:2], dt)
    with pytest.raises(ConfigError, match=r"dt must be a positive time step \[s\], got -1\.0"):
        DesiredTrajectory.from_positions(y, -1.0)


def test_bad_inputs_raise_package_errors(acrobot: SymbolicModel) -> None:
    traj = _trajectory(2, 5, 0.01)
    with pytest.raises(ShapeError, match=r"yd must have shape \(3, 2\), got shape \(4, 2\)"):
        DesiredTrajectory(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(NonFiniteError,
                       match=r"y must be finite \(no NaN or inf\), found non-finite entries at"):
        DesiredTrajectory(np.full((3, 2), np.nan), np.zeros((3, 2)))
    with pytest.raises(ConfigError,
                       match=r"actuated must list distinct joint indices in 0\.\.1, got \[2\]"):
        PDPolicy(traj, 1.0, 1.0, actuated=[2])
    with pytest.raises(ShapeError, match=r"gains must have shape \(2,\), got shape \(3,\)"):
        PDPolicy(traj, [1.0, 2.0, 3.0], 1.0)
    with pytest.raises(BoundsError,
                       match=r"control: lower bound 2 > upper bound 1 at index 0; each lower"):
        PDPolicy(traj, 1.0, 1.0, u_low=2.0, u_high=1.0)
    pol = PDPolicy(traj, 1.0, 1.0)
    with pytest.raises(ShapeError, match=r"x must have shape \(4,\), got shape \(3,\)"):
        pol.act(np.zeros(3), 0)
    with pytest.raises(ConfigError, match=r"time step must be a non-negative integer, got -1"):
        pol.act(np.zeros(4), -1)
    no_acc = DesiredTrajectory(traj.y, traj.yd)
    with pytest.raises(ConfigError,
                       match=r"feedforward=True needs desired accelerations: build the trajectory"):
        InverseDynamicsPolicy(acrobot, no_acc, 1.0, 1.0)  # feedforward needs ydd
    with pytest.raises(ShapeError,
                       match=r"model actuation matrix must have shape \(3, any\), got shape \(2,"):
        InverseDynamicsPolicy(acrobot, _trajectory(3, 5, 0.01), 1.0, 1.0)
    with pytest.raises(ConfigError,
                       match=r"weight W must be positive semi-definite; its smallest eigenvalue"):
        acceleration_weight(np.array([[1.0, 0.0], [0.0, -1.0]]), 2)
    with pytest.raises(ConfigError,
                       match=r"the actuation matrix S \(with the weight W\) must have full"):
        inverse_dynamics_torque(np.eye(2), np.zeros(2), np.zeros(2), np.zeros((2, 1)))
