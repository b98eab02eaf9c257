"""Trajectory and rollout records: frozen containers that results are built from."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ocskills.core.exceptions import ShapeError
from ocskills.core.types import FloatArray


@dataclass(frozen=True)
class Trajectory:
    """One executed episode.

    Attributes
    ----------
    states : ndarray, shape (T + 1, n_x)
        ``x_0 .. x_T``; fewer rows than ``T + 1`` never occur: a terminated episode stops early
        and ``T`` is the number of executed steps.
    controls : ndarray, shape (T, n_u)
        Applied controls ``u_0 .. u_{T-1}`` (after noise and clipping).
    dt : float
        Time step [s].
    step_costs : ndarray, shape (T,)
        Per-step cost ``c(x_t, u_t, t)``.
    terminated : bool
        Whether the episode ended in a terminal state (e.g. the robot fell).
    context : ndarray or None
        Context ``s^0`` of the episode (e.g. push force, cannon target), if any.
    info : dict
        Free-form extras (backend name, noise draws, ...).
    """

    states: FloatArray
    controls: FloatArray
    dt: float
    step_costs: FloatArray
    terminated: bool = False
    context: FloatArray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n_steps = self.controls.shape[0]
        if self.states.ndim != 2 or self.states.shape[0] != n_steps + 1:
            raise ShapeError("states", (n_steps + 1, None), self.states.shape)
        if self.step_costs.shape != (n_steps,):
            raise ShapeError("step_costs", (n_steps,), self.step_costs.shape)

    @property
    def n_steps(self) -> int:
        """Number of executed steps ``T``."""
        return int(self.controls.shape[0])

    @property
    def duration(self) -> float:
        """Executed time ``T * dt`` [s]."""
        return self.n_steps * self.dt

    @property
    def times(self) -> FloatArray:
        """Time stamps of the states, shape (T + 1,) [s]."""
        return np.arange(self.n_steps + 1, dtype=np.float64) * float(self.dt)

    @property
    def total_step_cost(self) -> float:
        """Sum of the per-step costs."""
        return float(np.sum(self.step_costs))


@dataclass(frozen=True)
class Rollout:
    """A trajectory together with the cost that the task assigns to it.

    Attributes
    ----------
    trajectory : Trajectory
        The executed episode.
    cost : float
        Episode cost: the task's extrinsic cost where it defines one, else the summed step costs.
    backend : str
        ``"symbolic"`` or ``"mujoco"``.
    """

    trajectory: Trajectory
    cost: float
    backend: str
