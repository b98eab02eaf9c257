"""Model learning (ch. 8.2.3) at its edges: the FIFO buffer's bookkeeping, the finite
differences at their boundaries, the LWR model's options, snapshots and every message in full.

Each test runs in well under a second; seeds and tolerances are stated where they matter.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError, UnknownNameError
from ocskills.core.records import Trajectory
from ocskills.learn.model_learning import (
    LwrDynamics,
    SampleBuffer,
    build_index,
    finite_difference_velocities,
    lwr_predict,
)
from ocskills.learn.regression.lwr import DEFAULT_RIDGE, DEFAULT_WEIGHT_CUTOFF


def _trajectory(states: np.ndarray, controls: np.ndarray, dt: float) -> Trajectory:
    return Trajectory(states, controls, dt, np.zeros(controls.shape[0]))


def _linear_data(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Samples of ``x_dot = A x + B u`` (n_x = 2, n_u = 1) with a seeded random ``A, B``."""
    rng = np.random.default_rng(seed)
    A, B = rng.standard_normal((2, 2)), rng.standard_normal((2, 1))
    x, u = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 1))
    return A, B, x, u


# -- finite differences --------------------------------------------------------------------
def test_finite_differences_on_a_quadratic_and_at_one_step() -> None:
    # x = t^2 sampled at dt = 0.1: forward (x_{t+1} - x_t) / dt = 2 t + dt, central 2 t from
    # t = 1 and the forward difference at t = 0 (exact arithmetic up to round-off, 1e-12)
    dt = 0.1
    t = np.arange(5) * dt
    states = (t**2)[:, None]
    cen = finite_difference_velocities(states, dt, "central")
    np.testing.assert_allclose(cen[0, 0], dt, atol=1e-12)
    np.testing.assert_allclose(cen[1:, 0], 2 * t[1:-1], atol=1e-12)
    # one step (T = 1): the central scheme has no interior point and is the forward one
    one = finite_difference_velocities(states[:2], dt, "central")
    np.testing.assert_allclose(one, [[dt]], atol=1e-12)
    # two steps: the central value at t = 1 is used
    two = finite_difference_velocities(states[:3], dt, "central")
    np.testing.assert_allclose(two[:, 0], [dt, 2 * dt], atol=1e-12)


def test_finite_difference_messages() -> None:
    with pytest.raises(UnknownNameError,
                       match=r"^unknown finite-difference method 'back'; valid finite-difference "
                             r"method names: central, forward$"):
        finite_difference_velocities(np.zeros((3, 1)), 0.1, "back")
    for dt in (0.0, -0.1, np.nan, np.inf):
        with pytest.raises(ConfigError,
                           match=r"^time step dt must be a positive finite number \[s\], got "):
            finite_difference_velocities(np.zeros((3, 1)), dt)
    with pytest.raises(ShapeError, match=r"^states must have shape \(any, any\), got shape"):
        finite_difference_velocities(np.zeros(3), 0.1)
    # the default method is "forward": (x_{t+1} - x_t) / dt
    np.testing.assert_allclose(finite_difference_velocities([[0.0], [1.0], [3.0]], 0.5),
                               [[2.0], [4.0]], atol=1e-12)


# -- the buffer ----------------------------------------------------------------------------
def test_buffer_messages_and_boundaries() -> None:
    with pytest.raises(ConfigError, match=r"^need n_x >= 1 and n_u >= 0, got n_x=0, n_u=1$"):
        SampleBuffer(0, 1)
    with pytest.raises(ConfigError, match=r"^need n_x >= 1 and n_u >= 0, got n_x=1, n_u=-1$"):
        SampleBuffer(1, -1)
    with pytest.raises(ConfigError, match=r"^buffer capacity must be >= 1, got 0$"):
        SampleBuffer(1, 0, capacity=0)
    buf = SampleBuffer(1, 0, capacity=1)  # the smallest buffer: uncontrolled, one sample
    buf.add([[1.0], [2.0]], np.zeros((2, 0)), [[3.0], [4.0]])
    np.testing.assert_array_equal(buf.inputs, [[2.0]])
    np.testing.assert_array_equal(buf.targets, [[4.0]])
    assert (len(buf), buf.n_seen, buf.n_x, buf.n_u) == (1, 2, 1, 0)


def test_ring_buffer_wraps_around_in_time_order() -> None:
    # capacity 4: batches of 3, 3, 4 (exactly the capacity), then 1 sample
    buf = SampleBuffer(1, 1, capacity=4)
    seen: list[float] = []
    for n in (3, 3, 4, 1):
        x = np.arange(len(seen), len(seen) + n, dtype=float)[:, None]
        seen.extend(x[:, 0])
        buf.add(x, 10 * x, -x)
        newest = np.array(seen[-4:])
        np.testing.assert_array_equal(buf.inputs, np.column_stack([newest, 10 * newest]))
        np.testing.assert_array_equal(buf.targets[:, 0], -newest)
    assert buf.n_seen == 11 and len(buf) == 4


def test_version_counts_changes_and_clear_empties() -> None:
    buf = SampleBuffer(2, 1, capacity=5)
    assert buf.version == 0 and len(buf) == 0
    buf.add(np.ones((2, 2)), np.ones((2, 1)), np.ones((2, 2)))
    assert buf.version == 1
    buf.clear()
    assert buf.version == 2 and len(buf) == 0 and buf.inputs.shape == (0, 3)
    assert buf.n_seen == 2  # the samples ever appended are still counted
    buf.add(np.full((3, 2), 7.0), np.zeros((3, 1)), np.zeros((3, 2)))  # writes from slot 0
    np.testing.assert_array_equal(buf.inputs[:, 0], [7.0, 7.0, 7.0])
    assert buf.version == 3 and len(buf) == 3


def test_state_dict_fields_and_messages() -> None:
    rng = np.random.default_rng(0)
    buf = SampleBuffer(2, 1, capacity=3)
    z, y = rng.standard_normal((4, 3)), rng.standard_normal((4, 2))
    buf.add(z[:, :2], z[:, 2:], y)
    sd = buf.state_dict()
    assert (sd["n_x"], sd["n_u"], sd["capacity"], sd["n_seen"]) == (2, 1, 3, 4)
    np.testing.assert_array_equal(sd["inputs"], z[1:])
    np.testing.assert_array_equal(sd["targets"], y[1:])
    again = SampleBuffer.from_state_dict(sd)
    assert (again.n_x, again.n_u, again.capacity, again.n_seen, len(again)) == (2, 1, 3, 4, 3)
    for key in ("n_x", "n_u", "capacity", "n_seen", "inputs", "targets"):
        partial = {k: v for k, v in sd.items() if k != key}
        with pytest.raises(ConfigError, match=rf"^buffer state is missing the entry '{key}'$"):
            SampleBuffer.from_state_dict(partial)
    wide = dict(sd, inputs=np.zeros((3, 4)))
    with pytest.raises(ShapeError, match=r"^inputs must have shape \(any, 3\), got shape \(3, 4\)"):
        SampleBuffer.from_state_dict(wide)


def test_add_trajectory_pairs_states_with_controls() -> None:
    # x_t (t < T) with u_t and the forward (or central) difference; returns T
    states = np.array([[0.0], [1.0], [3.0], [6.0]])
    controls = np.array([[0.5], [0.6], [0.7]])
    buf = SampleBuffer(1, 1)
    buf.add_trajectory(_trajectory(states, controls, 0.1))  # default: forward differences
    np.testing.assert_allclose(buf.targets[:, 0], [10.0, 20.0, 30.0], atol=1e-12)
    with pytest.raises(ShapeError, match=r"^trajectory\.states must have shape \(any, 1\), got "
                                         r"shape \(4, 2\)$"):
        buf.add_trajectory(_trajectory(np.zeros((4, 2)), controls, 0.1))
    for method, expected in (("forward", [10.0, 20.0, 30.0]), ("central", [10.0, 15.0, 25.0])):
        buf = SampleBuffer(1, 1)
        assert buf.add_trajectory(_trajectory(states, controls, 0.1), method=method) == 3
        np.testing.assert_array_equal(buf.inputs, np.column_stack([states[:3], controls]))
        np.testing.assert_allclose(buf.targets[:, 0], expected, atol=1e-12)


# -- the LWR model -------------------------------------------------------------------------
def test_model_defaults_and_messages() -> None:
    model = LwrDynamics(2, 1, 0.05, bandwidth=0.5)
    assert model.neighbours == 50  # max(50, 5 (d + 1)) with d = 3
    assert LwrDynamics(12, 1, 0.05, bandwidth=0.5).neighbours == 70  # 5 (13 + 1)
    assert (model.weight_cutoff, model.ridge) == (DEFAULT_WEIGHT_CUTOFF, DEFAULT_RIDGE)
    assert model.buffer.capacity == 100_000 and model.n_samples == 0
    assert (model.n_x, model.n_u, model.dt) == (2, 1, 0.05)
    custom = LwrDynamics(2, 1, 0.05, bandwidth=[0.1, 0.2, 0.3], capacity=7, neighbours=3,
                         weight_cutoff=1e-4, ridge=0.5)
    assert (custom.buffer.capacity, custom.neighbours, custom.weight_cutoff, custom.ridge) == (
        7, 3, 1e-4, 0.5)
    np.testing.assert_array_equal(custom.bandwidth, [0.1, 0.2, 0.3])
    for dt in (0.0, np.inf):
        with pytest.raises(ConfigError,
                           match=r"^time step dt must be a positive finite number \[s\], got "):
            LwrDynamics(2, 1, dt, bandwidth=0.5)
    with pytest.raises(ConfigError, match=r"^neighbours must be >= 1, got 0$"):
        LwrDynamics(2, 1, 0.05, bandwidth=0.5, neighbours=0)
    for ridge in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ConfigError, match=r"^ridge must be a positive finite number, got "):
            LwrDynamics(2, 1, 0.05, bandwidth=0.5, ridge=ridge)
    with pytest.raises(ConfigError,
                       match=r"^the LWR dynamics model has no data; call add_trajectory, "
                             r"add_samples or update\(buffer\) before step/jacobians$"):
        model.jacobians(np.zeros(2), np.zeros(1))
    with pytest.raises(ConfigError, match=r"^buffer has n_x=2, n_u=2; the model needs n_x=2, "
                                          r"n_u=1$"):
        model.update(SampleBuffer(2, 2))


def test_single_queries_return_unbatched_arrays() -> None:
    # seed 0, x_dot = A x + B u: exact to round-off (1e-9) at a single (n_x,), (n_u,) query
    A, B, x, u = _linear_data(0, 300)
    model = LwrDynamics(2, 1, 0.05, bandwidth=0.5)
    model.add_samples(x, u, x @ A.T + u @ B.T)
    xq, uq = np.array([0.3, -0.2]), np.array([0.4])
    f = model.continuous(xq, uq)
    assert f.shape == (2,)
    np.testing.assert_allclose(f, A @ xq + B @ uq, atol=1e-9)
    np.testing.assert_allclose(model.step(xq, uq), xq + 0.05 * (A @ xq + B @ uq), atol=1e-9)
    batch = model.continuous(np.vstack([xq, -xq]), np.vstack([uq, -uq]))
    np.testing.assert_allclose(batch, [A @ xq + B @ uq, -(A @ xq + B @ uq)], atol=1e-9)
    # continuous returns a copy: changing it does not change the cached prediction
    f[:] = 99.0
    np.testing.assert_allclose(model.continuous(xq, uq), A @ xq + B @ uq, atol=1e-9)
    fit = model.local_fit(xq, uq)
    assert fit.value.shape == (1, 2) and fit.jacobian.shape == (1, 2, 3)
    fit.value[:] = 99.0
    fit.jacobian[:] = 99.0
    A_d, B_d = model.jacobians(xq, uq)
    np.testing.assert_allclose(A_d, np.eye(2) + 0.05 * A, atol=1e-9)
    np.testing.assert_allclose(B_d, 0.05 * B, atol=1e-9)
    with pytest.raises(ShapeError, match=r"^x must have shape \(any, 2\), got shape \(3, 3\)$"):
        model.step(np.zeros((3, 3)), np.zeros((3, 1)))
    with pytest.raises(ShapeError, match=r"^u must have shape \(1,\), got shape \(2,\)$"):
        model.step(np.zeros(2), np.zeros(2))


def test_trajectory_dt_tolerance_and_given_velocities() -> None:
    # the trajectory's dt must equal the model's to a relative 1e-9 (no absolute slack)
    states, controls = np.array([[0.0], [1.0], [3.0]]), np.array([[0.0], [1.0]])
    model = LwrDynamics(1, 1, 0.05, bandwidth=1.0)
    model.add_trajectory(_trajectory(states, controls, 0.05 * (1 + 5e-10)))
    assert model.n_samples == 2
    for dt in (0.05 * (1 + 2e-9), 0.05 + 5e-9, 0.05 * (1 + 1e-6)):
        with pytest.raises(ConfigError, match=r"^trajectory dt=\S+ s differs from the model "
                                              r"dt=0\.05 s$"):
            model.add_trajectory(_trajectory(states, controls, dt))
    # measured velocities are used as given, not the finite differences (20, 40)
    model.add_trajectory(_trajectory(states, controls, 0.05), x_dot=[[-1.0], [-2.0]])
    np.testing.assert_array_equal(model.buffer.targets[2:, 0], [-1.0, -2.0])
    # central differences reach the buffer: (3 - 0) / 0.1 = 30 at t = 1
    model.add_trajectory(_trajectory(states, controls, 0.05), method="central")
    np.testing.assert_allclose(model.buffer.targets[4:, 0], [20.0, 30.0], atol=1e-12)


def test_refit_false_keeps_the_fit_until_refit() -> None:
    A, B, x, u = _linear_data(1, 200)
    model = LwrDynamics(2, 1, 0.05, bandwidth=0.5)
    model.add_samples(x, u, x @ A.T + u @ B.T)
    before = model.continuous(x[:2], u[:2])
    model.add_samples(x, u, 3 * (x @ A.T + u @ B.T), refit=False)
    assert model.n_samples == 200 and len(model.buffer) == 400
    np.testing.assert_array_equal(model.continuous(x[:2], u[:2]), before)
    states = np.zeros((3, 2))
    model.add_trajectory(_trajectory(states, np.zeros((2, 1)), 0.05), refit=False)
    assert model.n_samples == 200
    model.refit()
    assert model.n_samples == 402
    model.update()  # refit on its own buffer
    assert model.n_samples == 402


def test_update_keeps_the_model_capacity_and_empty_buffers_unfit() -> None:
    # a shared buffer of 80 samples into a model of capacity 50: the newest 50
    A, B, x, u = _linear_data(2, 80)
    shared = SampleBuffer(2, 1)
    shared.add(x, u, x @ A.T + u @ B.T)
    model = LwrDynamics(2, 1, 0.05, bandwidth=0.5, capacity=50)
    model.update(shared)
    assert model.buffer.capacity == 50 and model.n_samples == 50
    np.testing.assert_array_equal(model.buffer.inputs, shared.inputs[30:])
    np.testing.assert_array_equal(model.buffer.targets, shared.targets[30:])
    assert model.buffer is not shared
    model.update(SampleBuffer(2, 1))  # an empty snapshot: no fit, no data error
    assert model.n_samples == 0
    with pytest.raises(ConfigError, match=r"^the LWR dynamics model has no data"):
        model.step(np.zeros(2), np.zeros(1))


def test_buffer_add_messages() -> None:
    buf = SampleBuffer(2, 1)
    with pytest.raises(ShapeError, match=r"^x must have shape \(any, 2\), got shape \(3, 3\)$"):
        buf.add(np.zeros((3, 3)), np.zeros((3, 1)), np.zeros((3, 2)))
    with pytest.raises(ShapeError, match=r"^u must have shape \(3, 1\), got shape \(3, 2\)$"):
        buf.add(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
    assert len(buf) == 0 and buf.version == 0 and buf.n_seen == 0


def test_model_predictions_are_lwr_with_its_options() -> None:
    # the model's f_hat is lwr_predict on its buffer with its k, cutoff and ridge (seed 4,
    # nonlinear data so that the options matter; same arithmetic: 1e-12)
    rng = np.random.default_rng(4)
    z = rng.uniform(-1, 1, (400, 3))
    y = np.column_stack([np.sin(3 * z[:, 0]) * z[:, 2], z[:, 1] ** 2])
    zq = rng.uniform(-0.9, 0.9, (20, 3))
    opts = {"neighbours": 60, "weight_cutoff": 0.2, "ridge": 0.3}
    model = LwrDynamics(2, 1, 0.05, bandwidth=[0.2, 0.3, 0.4], **opts)  # type: ignore[arg-type]
    model.add_samples(z[:, :2], z[:, 2:], y)
    index = build_index(z, y, [0.2, 0.3, 0.4])
    ref = lwr_predict(index, zq, k=60, weight_cutoff=0.2, ridge=0.3)
    np.testing.assert_allclose(model.continuous(zq[:, :2], zq[:, 2:]), ref.value, atol=1e-12)
    default = lwr_predict(index, zq)
    assert np.abs(default.value - ref.value).max() > 1e-3  # the options make a difference
    for key, other in (("weight_cutoff", DEFAULT_WEIGHT_CUTOFF), ("ridge", DEFAULT_RIDGE)):
        args: dict[str, float] = {"k": 60, "weight_cutoff": 0.2, "ridge": 0.3, key: other}
        alt = lwr_predict(index, zq, **args)  # type: ignore[arg-type]
        assert np.abs(alt.value - ref.value).max() > 1e-6, key
    # k alone: 60 neighbours instead of the default 50
    wide = LwrDynamics(2, 1, 0.05, bandwidth=[0.2, 0.3, 0.4], neighbours=60)
    wide.add_samples(z[:, :2], z[:, 2:], y)
    ref_k = lwr_predict(index, zq, k=60)
    np.testing.assert_allclose(wide.continuous(zq[:, :2], zq[:, 2:]), ref_k.value, atol=1e-12)
    assert np.abs(ref_k.value - default.value).max() > 1e-6
    one = LwrDynamics(2, 1, 0.05, bandwidth=0.5, neighbours=1)  # the smallest k is allowed
    assert one.neighbours == 1


def test_step_and_jacobians_at_the_same_points_fit_once(monkeypatch: pytest.MonkeyPatch) -> None:
    # planners call step and jacobians at the same points: one local fit, until the next refit
    import ocskills.learn.model_learning.learned_dynamics as ld

    calls: list[int] = []

    def counting(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return lwr_predict(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(ld, "lwr_predict", counting)
    A, B, x, u = _linear_data(5, 100)
    model = LwrDynamics(2, 1, 0.05, bandwidth=0.5)
    model.add_samples(x, u, x @ A.T + u @ B.T)
    model.step(x[:4], u[:4])
    model.jacobians(x[:4], u[:4])
    assert len(calls) == 1
    model.step(x[1:5], u[1:5])  # other points: a new fit
    assert len(calls) == 2
    model.refit()
    model.step(x[1:5], u[1:5])  # the refit dropped the cached fit
    assert len(calls) == 3
