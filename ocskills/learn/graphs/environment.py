"""The one place where the graph learner acts in the true environment.

The agent knows the approximate model ``f_hat`` (the task's smooth ``dynamics``) and acts through
the task's environment step (:meth:`~ocskills.tasks.base.EpisodicTask.transition`) and costs;
rewards are negative costs and the training time is the simulated interaction time (thesis
Sec. 3.5.1).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ocskills.core.exceptions import DivergenceError
from ocskills.core.types import FloatArray
from ocskills.tasks.base import EpisodicTask


class Traversal(NamedTuple):
    """What one execution of a control sequence experienced.

    Attributes
    ----------
    final_state : ndarray, shape (n_x,)
        State after the last executed step.
    reward : float
        Sum of rewards ``-(step cost + event cost)``.
    time : float
        Simulated time [s] (executed steps times ``dt``).
    terminated : bool
        Whether the task ended (goal reached) during the execution.
    """

    final_state: FloatArray
    reward: float
    time: float
    terminated: bool


def execute_controls(task: EpisodicTask, x0: FloatArray, controls: FloatArray) -> Traversal:
    """Apply ``controls`` (n, n_u), clipped to the task's bounds, from ``x0`` in the environment.

    Stops early when the task terminates.

    Raises
    ------
    DivergenceError
        If the environment returns a non-finite state.
    """
    lo, hi = task.control_bounds
    x = np.asarray(x0, dtype=np.float64)
    total, steps, done = 0.0, 0, False
    for k, u_cmd in enumerate(controls):
        u = np.clip(u_cmd, lo, hi)
        nxt = np.asarray(task.transition(x, u, k), dtype=np.float64)
        if not np.all(np.isfinite(nxt)):
            raise DivergenceError(f"{task.name!r} produced a non-finite state at step {k}")
        total -= task.step_cost(x, u, k) + float(task.event_cost(x, u, nxt, k))
        x, steps = nxt, steps + 1
        if task.terminated(x):
            done = True
            break
    return Traversal(x, float(total), steps * task.dt, done)


def simulate_model(task: EpisodicTask, x0: FloatArray, controls: FloatArray) -> FloatArray:
    """The state reached under the approximate model ``f_hat`` (``task.dynamics``)."""
    lo, hi = task.control_bounds
    x = np.asarray(x0, dtype=np.float64)
    for u in controls:
        x = task.dynamics.step(x, np.clip(u, lo, hi))
    return x
