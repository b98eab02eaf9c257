"""Push perturbations: dqd = M^-1 J^T p from either model, checked against momentum."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ShapeError, UnknownNameError
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.sim.twin import MujocoTwin
from ocskills.tasks.push import push_state, push_velocity_jump


@pytest.mark.parametrize("name", robot_names())
def test_push_is_the_same_from_both_models(name: str) -> None:
    spec = robot_spec(name)
    pin_model = PinocchioModel.from_spec(spec)
    twin = MujocoTwin.from_spec(spec, dt=0.01)
    rng = np.random.default_rng(31)
    lo, hi = spec.joint_limits
    q = rng.uniform(np.maximum(lo, -1.0), np.minimum(hi, 1.0))
    p = np.array([rng.normal(0, 10), 0.0, rng.normal(0, 10)])
    frame = spec.tip_frame(spec.n_joints - 1)
    dqd = push_velocity_jump(pin_model, q, frame, p)
    np.testing.assert_allclose(push_velocity_jump(twin, q, frame, p), dqd, rtol=1e-9,
                               atol=1e-9)  # tol 1e-9
    # impulse-momentum: M dqd = J^T p
    np.testing.assert_allclose(pin_model.mass_matrix(q) @ dqd,
                               pin_model.frame_jacobian(frame, q).T @ p, atol=1e-10)


def test_push_on_point_mass_pendulum() -> None:
    # A horizontal impulse p at the tip (1 m above the pivot) of the upright pendulum:
    # omega = |r x p| / I with I = 2 kg * (0.5 m)^2 (+ 1e-9) = 0.5 kg m^2; a positive angle
    # tilts backwards (-x), so a push of 3 N s towards -x gives omega = +3 * 1 / 0.5 rad/s.
    spec = robot_spec("pendulum")
    model = PinocchioModel.from_spec(spec)
    dqd = push_velocity_jump(model, [0.0], "link_tip", [-3.0, 0.0, 0.0])
    assert dqd[0] == pytest.approx(3.0 * 1.0 / (0.5 + 1e-9), rel=1e-12)
    x = push_state(model, [0.0, 0.2], "link_tip", [-3.0, 0.0, 0.0])
    np.testing.assert_allclose(x, [0.0, 0.2 + dqd[0]], atol=1e-15)
    # a vertical push at the upright pendulum does nothing
    assert push_velocity_jump(model, [0.0], "link_tip", [0.0, 0.0, 5.0])[0] == pytest.approx(0.0)


def test_push_bad_inputs() -> None:
    model = PinocchioModel.from_spec(robot_spec("acrobot"))
    with pytest.raises(ShapeError, match=r"impulse must have shape \(3,\), got shape \(2,\)"):
        push_velocity_jump(model, [0.0, 0.0], "link2_tip", [1.0, 0.0])
    with pytest.raises(UnknownNameError, match=r"unknown frame"):
        push_velocity_jump(model, [0.0, 0.0], "hand", [1.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"x must have shape \(4,\), got shape \(2,\)"):
        push_state(model, [0.0, 0.0], "link2_tip", [1.0, 0.0, 0.0])
