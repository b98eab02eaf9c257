"""Episode loop and registry: noise, clipping, termination, validation, divergence."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from ocskills.core.exceptions import (
    ConfigError,
    DivergenceError,
    NonFiniteError,
    ShapeError,
    UnknownNameError,
)
from ocskills.core.shapes import FloatArray
from ocskills.tasks import make_task, rollout, task_names, task_options
from ocskills.tasks.viapoint import ViaPointTask


class ConstantPolicy:
    def __init__(self, u: FloatArray) -> None:
        self.u = u

    def act(self, x: FloatArray, t: int) -> FloatArray:
        return self.u


def test_registry_lists_all_thesis_tasks() -> None:
    expected = {
        "pendulum-swingup", "acrobot-swingup", "double-pendulum-swingup", "puddle-static",
        "puddle-dynamic-2d", "puddle-dynamic-3d", "viapoint-1d", "balance2-push",
        "balance4-push", "cannon", "arm3-reach",
    }
    assert set(task_names()) == expected


def test_unknown_task_lists_valid_names() -> None:
    with pytest.raises(UnknownNameError, match="viapoint-1d"):
        make_task("no-such-task")


def test_bad_option_names_and_values_raise_config_error() -> None:
    with pytest.raises(ConfigError, match="valid options"):
        make_task("viapoint-1d", bogus=1)
    with pytest.raises(ConfigError,
                       match=r"via_time \(0\.305 s\) must be a positive multiple of dt \(0\.01"):
        make_task("viapoint-1d", via_time=0.305)  # not a multiple of dt
    with pytest.raises(ConfigError, match=r"task 'puddle-dynamic-2d' has no option\(s\) dim; "
                                          r"valid options: mass, "):
        make_task("puddle-dynamic-2d", dim=3)  # fixed by the name
    assert "dim" not in task_options("puddle-dynamic-3d")


def test_noise_is_reproducible_and_recorded() -> None:
    task = make_task("viapoint-1d")
    u = np.zeros((task.horizon, 1))
    a, b = rollout(task, u, rng=7), rollout(task, u, rng=7)
    c = rollout(task, u, rng=8)
    np.testing.assert_array_equal(a.trajectory.states, b.trajectory.states)
    assert a.cost == b.cost and a.cost != c.cost
    # applied = commanded + noise (unbounded task: no clipping), noise std 20
    np.testing.assert_allclose(a.trajectory.controls, a.trajectory.info["noise"], atol=0)
    noise = np.concatenate([rollout(task, u, rng=s).trajectory.info["noise"] for s in range(40)])
    assert abs(noise.std() - 20.0) < 1.0  # 2000 samples: std error ~0.3
    quiet = rollout(task, u, rng=7, noise=False)
    assert np.all(quiet.trajectory.controls == 0.0)


def test_policy_and_open_loop_agree() -> None:
    task = make_task("puddle-dynamic-2d", noise_std=0.3)
    u = np.array([0.5, -0.2])
    r1 = rollout(task, ConstantPolicy(u), rng=3)
    r2 = rollout(task, np.tile(u, (task.horizon, 1)), rng=3)
    np.testing.assert_array_equal(r1.trajectory.states, r2.trajectory.states)
    assert r1.cost == r2.cost


def test_controls_are_clipped_to_bounds() -> None:
    task = make_task("puddle-dynamic-2d")
    r = rollout(task, np.full((5, 2), 10.0), rng=0)
    assert np.all(r.trajectory.controls == 2.0)
    assert np.all(r.trajectory.info["commanded"] == 10.0)


def test_termination_stops_the_episode() -> None:
    task = make_task("puddle-dynamic-2d", start=(0.85, 0.85))
    r = rollout(task, np.full((50, 2), 2.0), rng=0)
    assert r.trajectory.terminated
    assert r.trajectory.n_steps < 50
    assert task.in_goal(r.trajectory.states[-1, :2])
    assert not task.in_goal(r.trajectory.states[-2, :2])


def test_bad_inputs_raise_package_errors() -> None:
    task = make_task("viapoint-1d")
    with pytest.raises(ShapeError,
                       match=r"controls must have shape \(any, 1\), got shape \(50, 2\)"):
        rollout(task, np.zeros((50, 2)))
    with pytest.raises(NonFiniteError,
                       match=r"controls must be finite \(no NaN or inf\), found non-finite"):
        rollout(task, np.full((50, 1), np.nan))
    with pytest.raises(ShapeError,
                       match=r"policy output at step 0 must have shape \(1,\), got shape \(3,\)"):
        rollout(task, ConstantPolicy(np.zeros(3)))
    with pytest.raises(ConfigError, match="valid backends"):
        rollout(task, np.zeros((50, 1)), backend="bullet")
    with pytest.raises(ConfigError, match="valid backends: symbolic"):
        rollout(task, np.zeros((50, 1)), backend="mujoco")
    with pytest.raises(ConfigError, match=r"n_steps must be a positive integer, got 0"):
        rollout(task, ConstantPolicy(np.zeros(1)), n_steps=0)
    with pytest.raises(ConfigError, match="task 'viapoint-1d' has no context; pass context=None"):
        rollout(task, np.zeros((50, 1)), context=[1.0])  # task without context


@dataclass(eq=False)
class _Exploding(ViaPointTask):
    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        return np.full(2, np.nan) if t == 3 else super().transition(x, u, t)


def test_divergence_names_the_step() -> None:
    with pytest.raises(DivergenceError, match="step 3"):
        rollout(_Exploding(), np.zeros((50, 1)), rng=0)


def test_every_sequential_task_implements_the_task_protocol() -> None:
    from ocskills.core.protocols import Cost, Task
    from ocskills.tasks import TaskCost

    for name in task_names():
        task = make_task(name)
        if name == "cannon":
            with pytest.raises(ConfigError, match="contextual"):
                rollout(task, np.zeros((1, 2)))  # type: ignore[arg-type]
            continue
        assert isinstance(task, Task), name
        assert task.name == name
        assert isinstance(TaskCost(task), Cost)
        lo, hi = task.control_bounds
        assert lo.shape == hi.shape == (task.n_u,) == task.control_noise_std.shape
        x0 = task.initial_state(np.random.default_rng(0), task.sample_context(
            np.random.default_rng(0)))
        assert x0.shape == (task.n_x,)


def test_random_start_swingup_is_seeded() -> None:
    task = make_task("acrobot-swingup", random_start=True)
    a = rollout(task, np.zeros((2, 1)), rng=1).trajectory.states[0]
    b = rollout(task, np.zeros((2, 1)), rng=1).trajectory.states[0]
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a[:2]) <= np.pi) and np.all(a[2:] == 0)
