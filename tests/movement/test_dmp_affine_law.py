"""The PD-tracked DMP as an affine law: against the PD law and the DMP policy it stands for."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ShapeError
from ocskills.movement import (
    VIAPOINT_DMP_CONFIG,
    DmpParameters,
    DmpPolicy,
    dmp_affine_law,
    dmp_rollout,
    pd_affine_law,
)

DT, T = 0.01, 50


def test_pd_affine_law_is_the_pd_law() -> None:
    # k_t + K_t x = [ydd_t +] k_pos (y_t - q) + k_vel (yd_t - qd) at random states, with
    # constant gains and with a schedule (1e-12 abs.; seed 0)
    rng = np.random.default_rng(0)
    y, yd, ydd = rng.normal(size=(3, T + 1))
    kp_s, kv_s = rng.uniform(1, 100, T), rng.uniform(1, 20, T)
    for kp, kv, acc in ((40.0, 8.0, None), (kp_s, kv_s, None), (kp_s, kv_s, ydd)):
        K, k = pd_affine_law(y, yd, kp, kv, T, acc)
        assert K.shape == (T, 1, 2) and k.shape == (T, 1)
        kpt, kvt = np.broadcast_to(kp, (T,)), np.broadcast_to(kv, (T,))
        for t in (0, 17, T - 1):
            x = rng.normal(size=2)
            u = kpt[t] * (y[t] - x[0]) + kvt[t] * (yd[t] - x[1])
            if acc is not None:
                u += acc[t]
            assert (k[t] + K[t] @ x)[0] == pytest.approx(u, abs=1e-12)
    with pytest.raises(ShapeError, match=r"^y must have shape \(50,\), got shape \(49,\)$"):
        pd_affine_law(y[: T - 1], yd, 1.0, 1.0, T)  # shorter than the horizon
    with pytest.raises(ShapeError,
                       match=r"gains k_pos, k_vel must have shape \(50,\), got shape \(49,\)"):
        pd_affine_law(y, yd, np.ones(T - 1), 1.0, T)  # a schedule of the wrong length


@pytest.mark.parametrize("feedforward", [False, True])
def test_dmp_affine_law_is_the_dmp_policy(feedforward: bool) -> None:
    # the affine law of theta commands what the PD-tracked DmpPolicy of theta commands, at
    # random states along the horizon (1e-9 abs.; seed 1)
    rng = np.random.default_rng(1)
    theta = np.concatenate([rng.uniform(-80, 80, 10), [60.0, 15.0]])
    K, k = dmp_affine_law(theta, VIAPOINT_DMP_CONFIG, 0.0, 1.0, DT, T, feedforward)
    params = DmpParameters(theta[:10][None], theta[10:11], theta[11:12])
    policy = DmpPolicy(VIAPOINT_DMP_CONFIG, params, [0.0], [1.0], DT, feedforward=feedforward)
    for t in range(0, T, 7):
        x = rng.normal(size=2)
        assert (k[t] + K[t] @ x)[0] == pytest.approx(policy.act(x, t)[0], abs=1e-9)
    # without feed-forward k_t does not contain the acceleration
    traj = dmp_rollout(theta[:10][None], [0.0], [1.0], VIAPOINT_DMP_CONFIG, DT, T)
    expected = 60.0 * traj.y[:T, 0] + 15.0 * traj.yd[:T, 0]
    if feedforward:
        expected = expected + traj.ydd[:T, 0]
    np.testing.assert_allclose(k[:, 0], expected, rtol=1e-12, atol=1e-12)
    with pytest.raises(ShapeError,
                       match=r"DMP theta \[w, k_pos, k_vel\] must have shape \(12,\), got shape"):
        dmp_affine_law(theta[:-1], VIAPOINT_DMP_CONFIG, 0.0, 1.0, DT, T)
