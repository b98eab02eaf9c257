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
    """The env with ``backend="mujoco"`` steps the MuJoCo twin, as ``rollout`` does."""
    task = make_task("acrobot-swingup", integrator="semi_implicit_euler")
    assert isinstance(task, EpisodicTask)
    env = as_gym_env(task, backend="mujoco", noise=False)
    obs, info = env.reset(seed=0)
    lo, hi = task.control_bounds
    actions = np.random.default_rng(0).uniform(0.5 * lo, 0.5 * hi, size=(task.horizon, task.n_u))
    total, steps, done = 0.0, 0, False
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        total, steps, done = total + reward, steps + 1, terminated or truncated
        if done:
            break
    assert done and steps == task.horizon
    twin = rollout(task, actions, rng=0, backend="mujoco", noise=False, context=info["context"])
    model = rollout(task, actions, rng=0, noise=False, context=info["context"])
    # the same twin and the same floating-point operations: bit-identical states
    np.testing.assert_array_equal(obs, twin.trajectory.states[-1])
    np.testing.assert_allclose(-total, twin.cost, rtol=1e-12)
    # MuJoCo's Euler step is the model's semi-implicit Euler map: equal up to round-off, but
    # not bit-identical (so the env did not step the symbolic model instead)
    np.testing.assert_allclose(obs, model.trajectory.states[-1], rtol=0.0, atol=1e-9)
    assert not np.array_equal(obs, model.trajectory.states[-1])


def test_adapter_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError,
                       match=r"as_gym_env needs a sequential EpisodicTask, got CannonTask"):
        as_gym_env(make_task("cannon"))  # type: ignore[arg-type]
    for backend in ("mujoco", "bullet"):
        with pytest.raises(ConfigError, match=rf"^task 'viapoint-1d' does not support backend "
                                              rf"'{backend}'; valid backends: symbolic$"):
            as_gym_env(make_task("viapoint-1d"), backend=backend)
    gym_adapter._env_class.cache_clear()
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    try:
        with pytest.raises(MissingDependencyError, match=r"^gymnasium is required for this "
                                                         r"feature; install it with `pip "
                                                         r"install 'ocskills\[gym\]'`$"):
            as_gym_env(make_task("viapoint-1d"))
    finally:
        gym_adapter._env_class.cache_clear()


def test_the_control_noise_is_on_by_default() -> None:
    # via-point task, sigma = 20: a zero action moves the point only through the noise (seed 3)
    noisy, quiet = as_gym_env(make_task("viapoint-1d")), as_gym_env(make_task("viapoint-1d"),
                                                                     noise=False)
    for env in (noisy, quiet):
        env.reset(seed=3)
    x_noisy = noisy.step(np.zeros(1))[0]
    x_quiet = quiet.step(np.zeros(1))[0]
    np.testing.assert_array_equal(x_quiet, [0.0, 0.0])
    assert abs(x_noisy[1]) > 0.0
