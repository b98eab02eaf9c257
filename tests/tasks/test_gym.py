"""Gymnasium adapter: env checker, returns equal the episode cost, missing dependency."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, MissingDependencyError
from ocskills.tasks import EpisodicTask, as_gym_env, gym_adapter, make_task, rollout

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402


@pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*:UserWarning")
@pytest.mark.parametrize("name", ["pendulum-swingup", "puddle-dynamic-2d"])
def test_env_checker_passes(name: str) -> None:
    task = make_task(name, noise_std=0.1)
    assert isinstance(task, EpisodicTask)
    env = as_gym_env(task)
    check_env(env, skip_render_check=True)
    assert isinstance(env.action_space, gymnasium.spaces.Box)


@pytest.mark.parametrize("name", ["viapoint-1d", "balance4-push", "puddle-dynamic-2d"])
def test_return_equals_minus_episode_cost(name: str) -> None:
    task = make_task(name)
    assert isinstance(task, EpisodicTask)
    env = as_gym_env(task, noise=False)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(0)
    lo, hi = task.control_bounds
    lo, hi = np.maximum(lo, -30.0), np.minimum(hi, 30.0)
    actions = rng.uniform(0.2 * lo, 0.2 * hi, size=(task.horizon, task.n_u))
    total, steps = 0.0, 0
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        total += reward
        steps += 1
        if terminated or truncated:
            break
    ref = rollout(task, actions, rng=0, noise=False, context=info["context"])
    assert steps == ref.trajectory.n_steps
    np.testing.assert_allclose(obs, ref.trajectory.states[-1], rtol=1e-12)
    np.testing.assert_allclose(-total, ref.cost, rtol=1e-10)


def test_mujoco_backend_env() -> None:
    env = as_gym_env(make_task("acrobot-swingup", integrator="semi_implicit_euler"),
                     backend="mujoco")
    obs, _ = env.reset(seed=0)
    obs2, reward, *_ = env.step(np.array([1.0]))
    assert obs2.shape == (4,) and np.isfinite(reward)


def test_adapter_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError,
                       match=r"as_gym_env needs a sequential EpisodicTask, got CannonTask"):
        as_gym_env(make_task("cannon"))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="valid backends"):
        as_gym_env(make_task("viapoint-1d"), backend="mujoco")
    gym_adapter._env_class.cache_clear()
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    try:
        with pytest.raises(MissingDependencyError, match=r"ocskills\[gym\]"):
            as_gym_env(make_task("viapoint-1d"))
    finally:
        gym_adapter._env_class.cache_clear()
