r"""Data collection: episodes of a task turned into transitions ``(s, a, r, s', d = 1)``.

One episode is run by :func:`episode_transitions` (through ``ocskills.tasks.rollout``, the
task's own environment step); :func:`collect_transitions` runs ``n_fixed`` episodes from the
task's fixed start and ``n_random`` from random starts (the task's ``random_start`` option), as
in the data-collection phase of ch. 4.5. The reward is the negative step cost (event costs
included), ``r_t = -c(x_t, u_t)``; the last transition of an episode that ends in a terminal
state is marked terminal. States are stored as observations ``s = obs(x)`` (e.g. wrapped
angles, :class:`WrappedAngles`) so that the kernel regressors see a continuous state.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Policy
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.types import FloatArray
from ocskills.learn.value.history import Transitions, concatenate
from ocskills.tasks.base import EpisodicTask, rollout

#: Maps states (N, n_x) to observations (N, n_s).
Observation = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True)
class WrappedAngles:
    """Observation that wraps the first ``n_angles`` state entries to ``(-pi, pi]`` [rad]."""

    n_angles: int

    def __call__(self, states: FloatArray) -> FloatArray:
        """Observations of states (N, n_x) or (n_x,), same shape."""
        s = np.array(states, dtype=np.float64)
        a = s[..., : self.n_angles]
        s[..., : self.n_angles] = a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))
        return s


def identity(states: FloatArray) -> FloatArray:
    """The state itself as observation."""
    return np.asarray(states, dtype=np.float64)


def episode_transitions(
    task: EpisodicTask,
    policy: Policy,
    rng: np.random.Generator,
    observe: Observation = identity,
    n_steps: int | None = None,
    backend: str = "symbolic",
) -> tuple[Transitions, float]:
    """Run one episode and return its transitions and its return ``sum_t r_t``.

    Parameters
    ----------
    task : EpisodicTask
        Task (its ``initial_state`` decides the start).
    policy : Policy
        Behavior policy (exploration included).
    rng : Generator
        Randomness of the start and the task's control noise.
    observe : callable
        State -> observation map.
    n_steps : int, optional
        Episode length (default the task's horizon).
    backend : {"symbolic", "mujoco"}
        Where the episode runs (``"mujoco"``: the rigid-body tasks' MuJoCo twin).
    """
    traj = rollout(task, policy, rng, backend=backend, n_steps=n_steps).trajectory
    states = observe(traj.states)
    terminals = np.zeros(traj.n_steps, dtype=bool)
    if traj.terminated and traj.n_steps > 0:
        terminals[-1] = True
    rewards = -traj.step_costs
    data = Transitions.flat(states[:-1], traj.controls, rewards, states[1:], terminals)
    return data, float(np.sum(rewards))


def random_start_task(task: EpisodicTask) -> EpisodicTask:
    """A copy of ``task`` that starts at random states (its ``random_start`` option set).

    Raises
    ------
    ConfigError
        If the task has no ``random_start`` option.
    """
    if not (dataclasses.is_dataclass(task) and hasattr(task, "random_start")):
        raise ConfigError(f"task {task.name!r} has no random_start option; use n_random=0")
    return dataclasses.replace(task, random_start=True)


def collect_transitions(
    task: EpisodicTask,
    policy: Policy,
    n_fixed: int,
    n_random: int,
    rng: SeedLike = None,
    observe: Observation = identity,
    n_steps: int | None = None,
) -> Transitions:
    """Episodes from the fixed start and from random starts, as one block of transitions.

    Parameters
    ----------
    task : EpisodicTask
        Task with its fixed start.
    policy : Policy
        Exploring behavior policy.
    n_fixed, n_random : int
        Episodes from the fixed start and from random starts (``>= 0``, not both 0).
    rng : seed or Generator
        Randomness of starts and noise.
    observe : callable
        State -> observation map.
    n_steps : int, optional
        Steps per episode (default the task's horizon).
    """
    if n_fixed < 0 or n_random < 0 or n_fixed + n_random == 0:
        raise ConfigError(
            f"need n_fixed >= 0, n_random >= 0 and at least one episode, got {n_fixed}, {n_random}"
        )
    gen = make_rng(rng)
    tasks = [task] * n_fixed + ([random_start_task(task)] * n_random if n_random else [])
    blocks = [episode_transitions(t, policy, gen, observe, n_steps)[0] for t in tasks]
    return concatenate(*blocks)
