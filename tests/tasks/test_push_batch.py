"""A batch of push-balancing episodes equals the one-episode roll-outs of the task."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import FloatArray
from ocskills.movement.templates import (
    VelocityTemplatePolicy,
    VelocityTemplates,
    velocity_template_box,
)
from ocskills.tasks import rollout
from ocskills.tasks.balance2 import Balance2Push, balance2_reward_cost
from ocskills.tasks.balance4 import Balance4Push
from ocskills.tasks.push_batch import run_push_batch


def test_batch_equals_single_rollouts_and_the_reward_formula() -> None:
    # random template parameters (most fall) and two holding PD laws (one keeps balance);
    # same model step, so the costs agree to round-off (rtol 1e-10)
    task = Balance2Push(ranges="ch10.5.1", duration=2.0)
    lo, hi = velocity_template_box([-0.35, -0.05], [0.75, 1.55], [1000.0, 2000.0],
                                   [200.0, 400.0])
    templates = VelocityTemplates(np.zeros(2), lo, hi)
    w = np.random.default_rng(4).uniform(lo, hi, (4, templates.k))
    contexts = np.array([[25.0], [10.0], [2.0], [18.0]])
    steps = task.horizon_steps
    batch = run_push_batch(task, VelocityTemplatePolicy(templates, w, task.dt, steps), contexts)
    for i in range(4):
        single = VelocityTemplatePolicy(templates, w[i], task.dt, steps)
        one = rollout(task, single, context=contexts[i], noise=False)
        assert batch.costs[i] == pytest.approx(one.cost, rel=1e-10)
        assert batch.fallen[i] == one.trajectory.terminated
        t_fall = one.trajectory.duration if one.trajectory.terminated else 2.0
        assert batch.fall_times[i] == pytest.approx(t_fall, abs=1e-12)
        torque = 0.01 * np.sum(np.square(one.trajectory.controls))
        assert batch.costs[i] == pytest.approx(2000.0 * (t_fall - 2.0) ** 2 + torque, rel=1e-10)
    assert batch.fallen.all()  # random templates fall within 2 s
    # another cost mode of the task: the batch still gives the reward of ch. 10.5.1
    other = Balance2Push(ranges="ch10.5.1", duration=2.0, cost="ch7.5.2")
    again = run_push_batch(other, VelocityTemplatePolicy(templates, w, task.dt, steps), contexts)
    np.testing.assert_allclose(again.costs, batch.costs, rtol=1e-12)
    # the integral reading of the torque sum (torque_weight = 0.01 dt): the same fall times and
    # the torque part scaled by dt, against the trajectory's own reward (rtol 1e-10)
    scaled = run_push_batch(task, VelocityTemplatePolicy(templates, w, task.dt, steps), contexts,
                            torque_weight=0.01 * task.dt)
    np.testing.assert_array_equal(scaled.fall_times, batch.fall_times)
    one = rollout(task, VelocityTemplatePolicy(templates, w[0], task.dt, steps),
                  context=contexts[0], noise=False)
    assert scaled.costs[0] == pytest.approx(
        balance2_reward_cost(one.trajectory, 2.0, torque_weight=0.01 * task.dt), rel=1e-10)
    assert scaled.costs[0] < batch.costs[0]
    held = run_push_batch(task, Holding(), [[5.0], [60.0]])
    assert list(held.fallen) == [False, True]  # a small push is held, a huge one is not
    assert held.costs[0] == pytest.approx(rollout(task, HoldingOne(), context=[5.0],
                                                  noise=False).cost, rel=1e-10)


class Holding:
    """``u = -K x`` for every episode of the batch (a stiff upright PD law)."""

    def __init__(self, n_u: int = 2) -> None:
        self.n_u = n_u

    def act_batch(self, x: FloatArray, t: int) -> FloatArray:
        return -1000.0 * x[:, :2] - 300.0 * x[:, 2:]


class HoldingOne:
    """:class:`Holding` for one episode."""

    def act(self, x: FloatArray, t: int) -> FloatArray:
        return Holding().act_batch(x[None], t)[0]


def test_bad_input() -> None:
    task = Balance2Push(ranges="ch10.5.1", duration=0.5)
    with pytest.raises(ConfigError, match="control noise 10.0"):
        run_push_batch(Balance4Push(), Holding(), [[1.0]])
    with pytest.raises(ShapeError, match="contexts"):
        run_push_batch(task, Holding(), [1.0])

    class Wrong:
        def act_batch(self, x: FloatArray, t: int) -> FloatArray:
            return np.zeros((x.shape[0], 3))

    with pytest.raises(ShapeError, match="policy torques at step 0"):
        run_push_batch(task, Wrong(), [[1.0]])


def test_standing_episodes_keep_the_duration() -> None:
    task = Balance2Push(ranges="ch10.5.1", duration=0.5)
    held = run_push_batch(task, Holding(), [[5.0], [6.0]])
    assert held.fall_times.dtype == np.float64
    np.testing.assert_array_equal(held.fall_times, [0.5, 0.5])
    assert not held.fallen.any()
    with pytest.raises(ShapeError,
                       match=r"^contexts must have shape \(any, any\), got shape \(1,\)$"):
        run_push_batch(task, Holding(), [1.0])
