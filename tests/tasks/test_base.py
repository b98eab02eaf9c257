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
from ocskills.tasks import EpisodicTask, make_task, rollout, task_names, task_options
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
    with pytest.raises(ConfigError, match=r"^task 'viapoint-1d' has no option\(s\) bogus, other; "
                                          r"valid options: via_point, via_time, target, "
                                          r"duration, dt, noise_std, x0$"):
        make_task("viapoint-1d", other=2, bogus=1)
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


@dataclass(eq=False)
class _BaseCost(ViaPointTask):
    """The via-point task with the base class' episode cost and a terminal set ``phi > 0.6``."""

    extrinsic_cost = EpisodicTask.extrinsic_cost

    def terminated(self, x: FloatArray) -> bool:
        return bool(x[0] > 0.6)


def test_base_episode_cost_adds_the_final_cost_unless_terminated() -> None:
    task = _BaseCost()
    # u = 4 for 50 steps ends at phi = 0.5 (not terminated), phi_dot = 2
    full = rollout(task, np.full((50, 1), 4.0), noise=False)
    assert not full.trajectory.terminated and full.trajectory.n_steps == 50
    final = task.final_cost(full.trajectory.states[-1])
    assert final == pytest.approx(1e4 * (2.0**2 + 10 * 0.5**2), rel=1e-12)
    assert full.cost == pytest.approx(full.trajectory.total_step_cost + final, rel=1e-14)
    # u = 8: phi = 4 t^2 passes 0.6 at t = 0.39 s (step 39): terminated, no final cost
    short = rollout(task, np.full((50, 1), 8.0), noise=False)
    assert short.trajectory.terminated and short.trajectory.n_steps == 39
    assert short.cost == short.trajectory.total_step_cost
    assert task.final_cost(short.trajectory.states[-1]) > 0.0


def test_task_cost_is_the_step_and_final_cost() -> None:
    from ocskills.tasks import TaskCost

    task = make_task("viapoint-1d")
    cost = TaskCost(task)
    assert cost.task is task
    x, u = np.array([0.3, -1.5]), np.array([2.0])
    # at the via-point step: energy 5 dt 0.1 u^2 plus 1e5 (g_v - phi)^2
    assert cost.stage(x, u, 30) == pytest.approx(5 * 0.01 * 0.1 * 4 + 1e5 * 0.5**2, rel=1e-14)
    assert cost.stage(x, u, 29) == pytest.approx(5 * 0.01 * 0.1 * 4, rel=1e-14)
    assert cost.final(x) == pytest.approx(1e4 * (1.5**2 + 10 * 0.7**2), rel=1e-14)


def test_open_loop_controls_and_n_steps() -> None:
    task = make_task("puddle-dynamic-2d")
    with pytest.raises(ShapeError,
                       match=r"^controls must have shape \(any, 2\), got shape \(0, 2\)$"):
        rollout(task, np.zeros((0, 2)))
    one = rollout(task, np.array([[1.0, -2.0]]), noise=False)
    assert one.trajectory.n_steps == 1 and one.trajectory.states.shape == (2, 4)
    # a nested list is an open-loop sequence too
    listed = rollout(task, [[1.0, -2.0], [0.5, 0.5]], rng=2)  # type: ignore[arg-type]
    arr = rollout(task, np.array([[1.0, -2.0], [0.5, 0.5]]), rng=2)
    np.testing.assert_array_equal(listed.trajectory.states, arr.trajectory.states)
    assert rollout(task, np.zeros((3, 2)), n_steps=3).trajectory.n_steps == 3
    with pytest.raises(ConfigError, match=r"^n_steps=2 contradicts the 3 open-loop controls$"):
        rollout(task, np.zeros((3, 2)), n_steps=2)
    policy = ConstantPolicy(np.array([1.0, 1.0]))
    assert rollout(task, policy, n_steps=1).trajectory.n_steps == 1
    for bad in (True, 2.0, -1):
        with pytest.raises(ConfigError, match=rf"^n_steps must be a positive integer, got {bad}$"):
            rollout(task, policy, n_steps=bad)  # type: ignore[arg-type]


def test_rollout_refusals_in_full() -> None:
    with pytest.raises(ConfigError, match=r"^rollout needs a sequential EpisodicTask, got "
                                          r"CannonTask \(the cannon is a one-step contextual "
                                          r"task: use its cost\(context, params\)\)$"):
        rollout(make_task("cannon"), np.zeros((1, 2)))  # type: ignore[arg-type]
    task = make_task("viapoint-1d")
    with pytest.raises(ConfigError,
                       match=r"^unknown backend 'bullet'; valid backends: symbolic, mujoco$"):
        rollout(task, np.zeros((50, 1)), backend="bullet")
    with pytest.raises(ConfigError, match=r"^task 'viapoint-1d' does not support backend "
                                          r"'mujoco'; valid backends: symbolic$"):
        rollout(task, np.zeros((50, 1)), backend="mujoco")
    with pytest.raises(ConfigError,
                       match=r"^task 'viapoint-1d' has no MuJoCo twin; valid backends: symbolic$"):
        task.simulator()


@dataclass(eq=False)
class _BadStart(ViaPointTask):
    def initial_state(self, rng: np.random.Generator,
                      context: FloatArray | None = None) -> FloatArray:
        return np.zeros(3)


def test_initial_state_of_the_wrong_shape_is_named() -> None:
    with pytest.raises(ShapeError,
                       match=r"^initial state must have shape \(2,\), got shape \(3,\)$"):
        rollout(_BadStart(), np.zeros((50, 1)))


def test_context_is_drawn_from_the_rollout_generator() -> None:
    task = make_task("balance2-push")
    r = rollout(task, np.zeros((2, task.n_u)), rng=5, noise=False)
    expected = task.sample_context(np.random.default_rng(5))
    np.testing.assert_array_equal(r.trajectory.context, expected)
    x0 = task.initial_state(np.random.default_rng(0), expected)
    np.testing.assert_array_equal(r.trajectory.states[0], x0)


def test_divergence_message_names_the_task_backend_and_step() -> None:
    with pytest.raises(DivergenceError, match=r"^rollout of 'viapoint-1d' \(symbolic\) produced "
                                              r"a non-finite state at step 3$"):
        rollout(_Exploding(), np.zeros((50, 1)), rng=0)
    info = rollout(make_task("viapoint-1d"), np.zeros((50, 1)), rng=0).trajectory.info
    assert info["backend"] == "symbolic"


def test_register_task_builds_the_class_with_its_fixed_options() -> None:
    from ocskills.tasks.registry import TASKS, TaskEntry, register_task

    try:
        entry = register_task("viapoint-half", "ocskills.tasks.viapoint", "ViaPointTask",
                              {"target": 0.5})
        assert entry == TaskEntry("ocskills.tasks.viapoint", "ViaPointTask", {"target": 0.5})
        task = make_task("viapoint-half", via_point=0.1)
        assert isinstance(task, ViaPointTask) and (task.target, task.via_point) == (0.5, 0.1)
        assert "target" not in task_options("viapoint-half")
        with pytest.raises(ConfigError, match=r"^a task named 'viapoint-half' is already "
                                              r"registered; choose another name$"):
            register_task("viapoint-half", "ocskills.tasks.viapoint", "ViaPointTask")
        register_task("viapoint-half", "ocskills.tasks.viapoint", "ViaPointTask", replace=True)
        plain = make_task("viapoint-half")
        assert isinstance(plain, ViaPointTask) and plain.target == 1.0  # no fixed options
    finally:
        TASKS.remove("viapoint-half")
    assert "viapoint-half" not in task_names()
