"""Gymnasium adapter: any :class:`~ocskills.tasks.base.EpisodicTask` as a ``gymnasium.Env``.

gymnasium is the optional extra ``gym``; it is imported when :func:`as_gym_env` is called.

The environment runs the same step as :func:`~ocskills.tasks.base.rollout`: the action plus the
task's control noise (drawn from the env's ``np_random``), clipped to the bounds, then the
task's transition (or the MuJoCo twin). Reward ``= -(step cost + event cost)``, and at the end of
a full episode also ``- final cost``, so the return of an episode equals minus the task's summed
episode cost. ``terminated`` is the task's terminal condition (goal reached, fallen),
``truncated`` the end of the horizon. Observations are the task state ``x`` (float64).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, MissingDependencyError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.tasks.base import BACKENDS, EpisodicTask, Simulator


def _gymnasium() -> Any:
    try:
        import gymnasium
    except ImportError as exc:
        raise MissingDependencyError("gymnasium", "gym") from exc
    return gymnasium


@cache
def _env_class() -> type:
    gym = _gymnasium()
    spaces = gym.spaces

    class TaskEnv(gym.Env):  # type: ignore[name-defined]
        """A task as a gymnasium environment (see :mod:`ocskills.tasks.gym_adapter`)."""

        metadata: dict[str, Any] = {"render_modes": []}

        def __init__(self, task: EpisodicTask, backend: str, noise: bool) -> None:
            self.task = task
            self.backend = backend
            self.noise = noise
            lo, hi = task.control_bounds
            self.action_space = spaces.Box(lo.astype(np.float64), hi.astype(np.float64),
                                           dtype=np.float64)
            s_lo, s_hi = task.state_bounds
            self.observation_space = spaces.Box(s_lo.astype(np.float64), s_hi.astype(np.float64),
                                                dtype=np.float64)
            self._sim: Simulator | None = task.simulator() if backend == "mujoco" else None
            self._x: FloatArray = np.zeros(task.n_x)
            self._t = 0
            self.context: FloatArray | None = None

        def reset(
            self, *, seed: int | None = None, options: dict[str, Any] | None = None
        ) -> tuple[FloatArray, dict[str, Any]]:
            super().reset(seed=seed)
            opts = options or {}
            ctx = opts.get("context")
            rng = self.np_random
            self.context = (
                self.task.sample_context(rng) if ctx is None else self.task.check_context(ctx)
            )
            self._x = check_array(
                "initial state", self.task.initial_state(rng, self.context), (self.task.n_x,)
            )
            if self._sim is not None:
                self._sim.reset(self._x)
            self._t = 0
            return self._x.copy(), {"context": self.context}

        def step(
            self, action: ArrayLike
        ) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
            task = self.task
            a = check_array("action", action, (task.n_u,))
            std = np.asarray(task.control_noise_std, dtype=np.float64)
            eps = self.np_random.standard_normal(task.n_u) * std if self.noise else 0.0
            lo, hi = task.control_bounds
            u = np.clip(a + eps, lo, hi)
            x = self._x
            if self._sim is None:
                x_next = task.transition(x, u, self._t)
            else:
                x_next = self._sim.step(u)
            cost = task.step_cost(x, u, self._t) + task.event_cost(x, u, x_next, self._t)
            self._t += 1
            terminated = task.terminated(x_next)
            truncated = (not terminated) and self._t >= task.horizon
            if truncated:
                cost += task.final_cost(x_next)
            self._x = np.asarray(x_next, dtype=np.float64)
            info = {"cost": float(cost), "applied_control": u, "t": self._t}
            return self._x.copy(), -float(cost), bool(terminated), bool(truncated), info

    return TaskEnv


def as_gym_env(task: EpisodicTask, backend: str = "symbolic", noise: bool = True) -> Any:
    """Wrap ``task`` as a ``gymnasium.Env`` with ``Box`` spaces.

    Parameters
    ----------
    task : EpisodicTask
        A sequential task (not the cannon, which is a one-step contextual task).
    backend : {"symbolic", "mujoco"}
        Environment step: the task's transition or its MuJoCo twin.
    noise : bool
        Add the task's control noise.

    Raises
    ------
    MissingDependencyError
        If gymnasium is not installed (``pip install 'ocskills[gym]'``).
    ConfigError
        For a task that is not an :class:`EpisodicTask` or an unsupported backend.
    """
    cls = _env_class()
    if not isinstance(task, EpisodicTask):
        raise ConfigError(
            f"as_gym_env needs a sequential EpisodicTask, got {type(task).__name__}"
        )
    if backend not in BACKENDS or backend not in task.backends:
        raise ConfigError(
            f"task {task.name!r} does not support backend {backend!r}; valid backends: "
            f"{', '.join(task.backends)}"
        )
    return cls(task, backend, noise)
