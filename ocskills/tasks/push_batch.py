r"""A batch of push-balancing episodes on the symbolic model, with the reward of ch. 10.5.1.

``B`` episodes run together: ``x_0^b`` upright with the velocities of push ``s^b`` (the task's
:meth:`~ocskills.tasks.rigid.PushBalanceTask.initial_state`), then at each control step ``t`` the
torques ``u^b_t = clip(policy.act_batch(x_t, t))`` and the model step
``x^b_{t+1} = f(x^b_t, u^b_t)`` for the episodes still standing; an episode ends at its first
fallen state. The cost of each is

.. math:: C = 2000\,(T_{fall} - T)^2 + w_u \sum_{t < T_{fall}/dt} u_t^\top u_t

(``T_{fall}`` the time of the fallen state, ``T`` the duration if it stays up; ``w_u`` =
``torque_weight``, 0.01 as written, ``0.01 dt`` for the reading of the sum as an integral), the
negative of
the reward of ch. 10.5.1 (:func:`~ocskills.tasks.balance2.balance2_reward_cost` of the episode),
whatever the task's own cost; for ``balance2-push`` in its default ``"ch10.5.1"`` cost mode it
is the same number as the one-episode :func:`~ocskills.tasks.base.rollout`'s cost.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.tasks.rigid import PushBalanceTask

__all__ = ["BatchPolicy", "PushBatch", "run_push_batch"]


class BatchPolicy(Protocol):
    """Torques for a batch of states at one control step."""

    def act_batch(self, x: FloatArray, t: int) -> FloatArray:
        """Torques (B, n_u) [Nm] for states ``x`` (B, n_x) at step ``t``."""
        ...


class PushBatch(NamedTuple):
    """Outcome of :func:`run_push_batch`.

    Attributes
    ----------
    costs : ndarray, shape (B,)
        ``C`` per episode (module docstring).
    fall_times : ndarray, shape (B,)
        ``T_fall`` [s] (the duration for the episodes that kept balance).
    fallen : ndarray of bool, shape (B,)
        Whether the robot fell.
    """

    costs: FloatArray
    fall_times: FloatArray
    fallen: np.ndarray


def run_push_batch(
    task: PushBalanceTask, policy: BatchPolicy, contexts: ArrayLike, torque_weight: float = 0.01
) -> PushBatch:
    """Run one episode per row of ``contexts`` (B, context_dim) (module docstring).

    ``torque_weight``: ``w_u`` of the cost [1/(N m)^2] (0.01, ch. 10.5.1).

    Raises
    ------
    ConfigError
        A task with control noise (the batch is noise-free).
    ShapeError
        Contexts or policy outputs of the wrong shape.
    DivergenceError
        A non-finite state.
    """
    noise = float(getattr(task, "noise_std", 0.0))
    if noise:
        raise ConfigError(f"run_push_batch runs noise-free episodes: task {task.name!r} has "
                          f"control noise {noise} (set noise_std=0)")
    s = check_array("contexts", contexts, (None, None))
    rng = np.random.default_rng(0)  # unused: the push context fixes the initial state
    x = np.array([task.initial_state(rng, c) for c in s])
    b, n_q = x.shape[0], task.n_q
    lo_u, hi_u = task.control_bounds
    lo_q, hi_q = task.joint_ranges
    costs = np.zeros(b)
    fall_times = np.full(b, float(task.duration))
    alive = np.ones(b, dtype=bool)  # the push leaves the robot upright (q = 0)
    for t in range(task.horizon_steps):
        if not np.any(alive):
            break
        u_all = np.asarray(policy.act_batch(x, t), dtype=np.float64)
        if u_all.shape != (b, task.n_u):
            raise ShapeError(f"policy torques at step {t}", (b, task.n_u), u_all.shape)
        idx = np.flatnonzero(alive)
        u = np.clip(u_all[idx], lo_u, hi_u)
        x_next = np.asarray(task.dynamics.step(x[idx], u)).reshape(idx.size, -1)
        if not np.all(np.isfinite(x_next)):
            raise DivergenceError(f"push-balancing batch produced a non-finite state at step {t}")
        x[idx] = x_next
        costs[idx] += torque_weight * np.sum(u * u, axis=1)
        fell = np.any((x_next[:, :n_q] < lo_q) | (x_next[:, :n_q] > hi_q), axis=1)
        t_fall = (t + 1) * task.dt
        costs[idx[fell]] += 2000.0 * (t_fall - task.duration) ** 2
        fall_times[idx[fell]] = t_fall
        alive[idx[fell]] = False
    return PushBatch(costs, fall_times, ~alive)
