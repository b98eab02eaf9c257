"""The DMP as a policy: tracking (PD, inverse dynamics, QP) and the linear Gaussian view."""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
import pytest
from dmp_demos import DT as DEMO_DT
from dmp_demos import dip_demo
from scipy.stats import multivariate_normal

from ocskills.control.tracking.controllers import DesiredTrajectory, InverseDynamicsPolicy
from ocskills.control.tracking.id_qp import ConstrainedInverseDynamicsPolicy
from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.protocols import Policy
from ocskills.movement import (
    DMP_FORMS,
    VIAPOINT_DMP_CONFIG,
    DmpGaussianPolicy,
    DmpParameters,
    DmpPolicy,
    dmp_rollout,
    imitate,
    policy_features,
)
from ocskills.movement.dmp.primitive import acceleration, drive
from ocskills.tasks import make_task, rollout

CFG = VIAPOINT_DMP_CONFIG
DT = 0.01  # the via-point task's step [s]


def _params(n_dofs: int, seed: int, k_pos: float = 60.0, k_vel: float = 15.0) -> DmpParameters:
    rng = np.random.default_rng(seed)
    return DmpParameters(rng.uniform(-20, 20, size=(n_dofs, CFG.n_basis)),
                         np.full(n_dofs, k_pos), np.full(n_dofs, k_vel))


@pytest.mark.parametrize("form", DMP_FORMS)
def test_linear_policy_features(form: str) -> None:
    cfg = dataclasses.replace(CFG, form=form)
    rng = np.random.default_rng(30)
    w = rng.normal(size=(3, cfg.n_basis)) * 40
    y0, g, y, yd = (rng.normal(size=3) for _ in range(4))
    for t in (0.0, 0.07, 0.33):
        phi, k = policy_features(t, y, yd, y0, g, cfg)
        assert phi.shape == (3, cfg.n_basis) and k.shape == (3,)
        # a = Phi w + k is the transformation system's acceleration (1e-10 relative)
        expected = acceleration(y, yd, g, drive(t, y0, g, w, cfg), cfg)
        np.testing.assert_allclose(np.sum(phi * w, axis=1) + k, expected, rtol=1e-10)
        # thesis: Phi = Psi s / (tau^2 sum Psi) (unscaled forms)
        s = np.exp(-cfg.alpha_s * t / cfg.tau)
        psi = np.exp(-0.5 * (s - cfg.centers) ** 2 / cfg.widths**2)
        if form != "schaal":
            np.testing.assert_allclose(phi[0], psi * s / (cfg.tau**2 * psi.sum()), rtol=1e-12)


def test_gaussian_policy_sampling_and_density() -> None:
    w = np.random.default_rng(31).normal(size=(2, CFG.n_basis)) * 30
    pol = DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=[2.0, 0.5])
    y, yd = np.array([0.1, -0.2]), np.array([0.5, 0.0])
    mean = pol.mean(0.1, y, yd)
    rng = np.random.default_rng(32)
    draws = np.array([pol.sample(0.1, y, yd, rng) for _ in range(4000)])
    # sample mean within 4 standard errors, sample std within 5 %
    assert np.all(np.abs(draws.mean(axis=0) - mean) < 4 * np.array([2.0, 0.5]) / np.sqrt(4000))
    np.testing.assert_allclose(draws.std(axis=0), [2.0, 0.5], rtol=0.05)
    a = mean + np.array([0.3, -0.1])
    ref = multivariate_normal(mean, np.diag([4.0, 0.25])).logpdf(a)
    np.testing.assert_allclose(pol.log_prob(a, 0.1, y, yd), ref, rtol=1e-12)
    with pytest.raises(ConfigError, match="noise_std"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=-1.0)


def test_default_tracker_is_the_thesis_pd_law() -> None:
    params = _params(2, 33)
    pol = DmpPolicy(CFG, params, [0.0, 0.5], [1.0, -0.5], DT)
    assert isinstance(pol, Policy)
    rng = np.random.default_rng(34)
    for t in (0, 17, 49, 80):  # steps past the end hold the last desired sample
        x = rng.normal(size=4)
        i = min(t, 50)
        y, yd = pol.desired.y[i], pol.desired.yd[i]
        u = params.k_pos * (y - x[:2]) + params.k_vel * (yd - x[2:])
        np.testing.assert_allclose(pol.act(x, t), u, rtol=1e-12)
    ff = DmpPolicy(CFG, params, [0.0, 0.5], [1.0, -0.5], DT, feedforward=True)
    x = rng.normal(size=4)
    np.testing.assert_allclose(ff.act(x, 5) - pol.act(x, 5), pol.desired.ydd[5], rtol=1e-12)


def test_desired_trajectory_and_generalization() -> None:
    params = _params(1, 35)
    pol = DmpPolicy(CFG, params, [0.0], [1.0], DT)
    ref = dmp_rollout(params.weights, [0.0], [1.0], CFG, DT, 50)
    np.testing.assert_array_equal(pol.desired.y, ref.y)  # n_steps = T / dt = 50
    far = pol.with_goal([2.0]).with_config(duration=3.0)  # 300 steps: settles
    assert far.desired.y.shape == (301, 1) and abs(far.desired.y[-1, 0] - 2.0) < 1e-3
    moved = pol.with_start([-0.5])
    assert moved.desired.y[0, 0] == -0.5 and moved.goal[0] == 1.0
    eps = np.random.default_rng(39).normal(size=(50, 1, CFG.n_basis))
    noisy = DmpPolicy(CFG, params, [0.0], [1.0], DT, weight_noise=eps)
    np.testing.assert_array_equal(
        noisy.desired.y, dmp_rollout(params.weights, [0.0], [1.0], CFG, DT, 50,
                                     weight_noise=eps).y)
    stiff = pol.with_parameters(dataclasses.replace(params, k_pos=np.array([90.0])))
    np.testing.assert_allclose(stiff.act(np.zeros(2), 0), 0.0, atol=1e-12)  # on the plan


def test_tracks_on_the_viapoint_task() -> None:
    task = make_task("viapoint-1d")
    w = imitate(dip_demo(), DEMO_DT, CFG).weights  # a smooth, via-point-like movement
    params = DmpParameters(w, np.array([100.0]), np.array([20.0]))
    options: dict[str, Any] = dict(feedforward=True, substeps=10)
    pol = DmpPolicy(CFG, params, [0.0], [1.0], DT, **options)
    traj = rollout(task, pol, rng=0, noise=False).trajectory
    q = traj.states[:, 0]
    err = np.abs(q - pol.desired.y[:, 0]).max()
    # plan at dt = 10 ms, controls held over 10 ms (exact ZOH plant): the feed-forward PD
    # tracks to 3 % of the range
    assert err < 3e-2 * np.ptp(pol.desired.y), err
    theta = pol.parameters.to_vector()
    again = DmpPolicy.from_vector(theta, CFG, 1, [0.0], [1.0], DT, **options)
    np.testing.assert_array_equal(again.act(traj.states[3], 3), pol.act(traj.states[3], 3))


class _TwoLinkLike:
    """Constant mass matrix and gravity-like bias: enough for the tracking controllers."""

    actuation_matrix = np.eye(2)

    def mass_matrix(self, q: Any) -> np.ndarray:
        return np.array([[2.0, 0.3], [0.3, 1.0]])

    def bias(self, q: Any, qd: Any) -> np.ndarray:
        return np.array([9.81 * np.sin(q[0]), 0.1 * qd[1]])


def test_plug_in_inverse_dynamics_trackers() -> None:
    model = _TwoLinkLike()
    params = _params(2, 37)

    def inv_dyn(traj: DesiredTrajectory, kp: np.ndarray, kv: np.ndarray) -> Policy:
        return InverseDynamicsPolicy(model, traj, kp, kv, feedforward=False)

    def qp(traj: DesiredTrajectory, kp: np.ndarray, kv: np.ndarray) -> Policy:
        return ConstrainedInverseDynamicsPolicy(model, traj, kp, kv, -5.0, 5.0,
                                                feedforward=False)

    pd = DmpPolicy(CFG, params, [0.0, 0.0], [0.5, -0.5], DT)
    pol = DmpPolicy(CFG, params, [0.0, 0.0], [0.5, -0.5], DT, tracker=inv_dyn)
    x = np.array([0.1, -0.1, 0.2, 0.3])
    z = pd.act(x, 10)  # the PD law gives the desired acceleration
    u = model.mass_matrix(x[:2]) @ z + model.bias(x[:2], x[2:])  # eq. (5.1)
    np.testing.assert_allclose(pol.act(x, 10), u, rtol=1e-10)
    limited = DmpPolicy(CFG, params, [0.0, 0.0], [0.5, -0.5], DT, tracker=qp)
    ul = limited.act(x, 10)
    assert np.all(np.abs(ul) <= 5.0 + 1e-6)  # within the torque limits (OSQP tolerance)
    if np.all(np.abs(u) < 5.0 - 1e-3):  # inactive limits: the QP is eq. (5.1) (1e-4, OSQP)
        np.testing.assert_allclose(ul, u, atol=1e-4)


def test_policy_bad_inputs() -> None:
    params = _params(2, 38)
    with pytest.raises(ShapeError, match="goal"):
        DmpPolicy(CFG, params, [0.0, 0.0], [1.0], DT)
    with pytest.raises(ShapeError, match="weights"):
        DmpPolicy(dataclasses.replace(CFG, n_basis=5), params, [0.0, 0.0], [1.0, 1.0], DT)
    with pytest.raises(ConfigError, match="dt"):
        DmpPolicy(CFG, params, [0.0, 0.0], [1.0, 1.0], 0.0)
    pol = DmpPolicy(CFG, params, [0.0, 0.0], [1.0, 1.0], DT)
    with pytest.raises(ShapeError, match="x"):
        pol.act(np.zeros(3), 0)
    with pytest.raises(ConfigError, match="time step"):
        pol.act(np.zeros(4), -1)
    theta = params.to_vector()
    theta[-1] = 101.0
    with pytest.raises(BoundsError, match=r"k_vel\[1\]"):
        DmpPolicy.from_vector(theta, CFG, 2, [0.0, 0.0], [1.0, 1.0], DT)


@pytest.mark.parametrize("form", DMP_FORMS)
def test_gaussian_policy_mean_is_the_transformation_system(form: str) -> None:
    """``mean`` is the DMP's acceleration ``Phi w + k`` per DoF, not only its own samples' mean.

    Seed 40; same arithmetic up to the order of the sums, 1e-12 relative.
    """
    cfg = dataclasses.replace(CFG, form=form)
    rng = np.random.default_rng(40)
    w = rng.normal(size=(3, cfg.n_basis)) * 30
    y0, g, y, yd = (rng.normal(size=3) for _ in range(4))
    pol = DmpGaussianPolicy(cfg, w, y0, g)
    for t in (0.0, 0.05, 0.21):
        expected = acceleration(y, yd, g, drive(t, y0, g, w, cfg), cfg)
        np.testing.assert_allclose(pol.mean(t, y, yd), expected, rtol=1e-12)


def test_gaussian_policy_noise_and_arguments() -> None:
    """Default ``noise_std = 0``: samples are the mean; a draw is ``mean + std z`` per DoF."""
    w = np.random.default_rng(41).normal(size=(2, CFG.n_basis)) * 30
    y, yd = np.array([0.1, -0.2]), np.array([0.5, 0.0])
    quiet = DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0])
    np.testing.assert_array_equal(quiet.noise_std, [0.0, 0.0])
    np.testing.assert_array_equal(quiet.sample(0.1, y, yd, np.random.default_rng(0)),
                                  quiet.mean(0.1, y, yd))
    with pytest.raises(ConfigError, match=r"^log_prob needs noise_std > 0 on every DoF$"):
        quiet.log_prob([0.0, 0.0], 0.1, y, yd)
    noisy = DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=[2, 1])
    assert noisy.noise_std.dtype == np.float64
    z = np.random.default_rng(42).standard_normal(2)
    np.testing.assert_allclose(noisy.sample(0.1, y, yd, np.random.default_rng(42)),
                               noisy.mean(0.1, y, yd) + [2.0, 1.0] * z, rtol=1e-15)
    with pytest.raises(ConfigError, match=r"^log_prob needs noise_std > 0 on every DoF$"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], [1.0, 0.0]).log_prob(
            [0.0, 0.0], 0.1, y, yd)
    for bad, message in ((w[0], r"weights must have shape \(any, any\), got shape \(10,\)"),
                         (w[:, :9], r"weights must have shape \(any, 10\), got shape \(2, 9\)")):
        with pytest.raises(ShapeError, match=f"^{message}$"):
            DmpGaussianPolicy(CFG, bad, [0.0, 0.0], [1.0, -1.0])
    with pytest.raises(ShapeError, match=r"^start must have shape \(2,\), got shape \(3,\)$"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0, 0.0], [1.0, -1.0])
    with pytest.raises(ShapeError, match=r"^goal must have shape \(2,\), got shape \(1,\)$"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0])


def test_gaussian_density_normalisation_and_argument_names() -> None:
    """``log N`` against scipy with ``prod(std) != 1`` (it was 1 in the test above; 1e-12)."""
    w = np.random.default_rng(43).normal(size=(2, CFG.n_basis)) * 30
    pol = DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=[2.0, 1.0])
    y, yd = np.array([0.1, -0.2]), np.array([0.5, 0.0])
    a = pol.mean(0.1, y, yd) + np.array([0.3, -0.1])
    ref = multivariate_normal(pol.mean(0.1, y, yd), np.diag([4.0, 1.0])).logpdf(a)
    np.testing.assert_allclose(pol.log_prob(a, 0.1, y, yd), ref, rtol=1e-12)
    with pytest.raises(ShapeError, match=r"^a must have shape \(2,\), got shape \(3,\)$"):
        pol.log_prob(np.zeros(3), 0.1, y, yd)
    with pytest.raises(ShapeError, match=r"^start must have shape \(any,\), got shape \(1, 2\)$"):
        policy_features(0.1, y, yd, [[0.0, 0.0]], [1.0, -1.0], CFG)
    with pytest.raises(ShapeError, match=r"^goal must have shape \(2,\), got shape \(3,\)$"):
        policy_features(0.1, y, yd, [0.0, 0.0], [1.0, -1.0, 0.0], CFG)
    with pytest.raises(ShapeError, match=r"^y must have shape \(2,\), got shape \(1,\)$"):
        policy_features(0.1, y[:1], yd, [0.0, 0.0], [1.0, -1.0], CFG)
    with pytest.raises(ShapeError, match=r"^yd must have shape \(2,\), got shape \(3,\)$"):
        policy_features(0.1, y, np.zeros(3), [0.0, 0.0], [1.0, -1.0], CFG)


def test_gaussian_policy_noise_std_text_and_shape_refused() -> None:
    """Text is refused (numpy would read "0.5" as 0.5), a wrong size is our ShapeError (it was
    numpy's broadcast ValueError), a scalar and a 1-entry list broadcast to every DoF."""
    w = np.zeros((2, CFG.n_basis))
    with pytest.raises(ShapeError,
                       match=r"^noise_std must be numeric, got str '0\.5'$"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std="0.5")
    with pytest.raises(ShapeError, match=r"^noise_std must have shape \(2,\), got shape \(3,\)$"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=np.ones(3))
    with pytest.raises(ShapeError, match=r"^noise_std must have shape \(2,\), got shape \(1, 2\)$"):
        DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=[[0.1, 0.2]])
    for std in (0.3, [0.3]):
        pol = DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=std)
        np.testing.assert_array_equal(pol.noise_std, [0.3, 0.3])


def test_gaussian_policy_noise_std_value_messages_in_full() -> None:
    """NaN, inf and negative standard deviations: one ConfigError naming the value given."""
    w = np.zeros((2, CFG.n_basis))
    for std, shown in ((np.nan, "nan"), ([0.1, np.inf], "[0.1, inf]"), (-1.0, "-1.0"),
                       ([0.2, -0.5], "[0.2, -0.5]")):
        with pytest.raises(ConfigError, match=r"^noise_std must be finite and >= 0, got "
                                              + re.escape(shown) + "$"):
            DmpGaussianPolicy(CFG, w, [0.0, 0.0], [1.0, -1.0], noise_std=std)
