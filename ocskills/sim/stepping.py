"""A MuJoCo twin as the step of a roll-out: ``substeps`` MuJoCo steps per control step.

The control step ``dt`` of a model is a whole multiple ``substeps`` of the twin's time step.
:class:`TwinStepper` is the stateful :class:`~ocskills.core.protocols.Simulator` of single
roll-outs (one twin, stepped on); :func:`batch_step` is the batched step
``f(X, U, t)`` (B, n_x) of :func:`~ocskills.core.rollout.simulate`, one ``mujoco.rollout`` call
per control step that restarts every roll-out from its ``(q, qd)``.
"""

from __future__ import annotations

import math

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.rollout import StepFunction
from ocskills.core.types import FloatArray
from ocskills.sim.twin import MujocoTwin


def control_substeps(dt: float, twin_dt: float) -> int:
    """``dt / twin_dt`` as a positive integer.

    Raises
    ------
    ConfigError
        If the control step ``dt`` [s] is no whole multiple of the twin's step ``twin_dt`` [s].
    """
    ratio = float(dt) / float(twin_dt)
    substeps = int(round(ratio))
    if substeps < 1 or not math.isclose(ratio, substeps, rel_tol=1e-9):
        raise ConfigError(
            f"the model's dt = {float(dt):g} s must be a whole multiple of the twin's time step "
            f"{float(twin_dt):g} s"
        )
    return substeps


class TwinStepper:
    """A :class:`MujocoTwin` as a ``Simulator``: ``substeps`` MuJoCo steps per control step.

    Parameters
    ----------
    twin : MujocoTwin
        The twin (its state is the simulator's state).
    substeps : int
        MuJoCo steps per control step (>= 1).
    """

    def __init__(self, twin: MujocoTwin, substeps: int) -> None:
        self.twin = twin
        self.substeps = int(substeps)

    def reset(self, x: FloatArray) -> None:
        """Set the twin's state ``[q, qd]``."""
        self.twin.set_state(x)

    def step(self, u: FloatArray) -> FloatArray:
        """One control step (``substeps`` MuJoCo steps with ``ctrl = u``); the next state."""
        x = self.twin.get_state()
        for _ in range(self.substeps):
            x = self.twin.step(u)
        return x


def batch_step(twin: MujocoTwin, substeps: int) -> StepFunction:
    """The batched step ``f(X, U, t)``: ``substeps`` MuJoCo steps from each state of ``X``.

    ``X`` (B, n_x), ``U`` (B, n_u) -> (B, n_x), through :meth:`MujocoTwin.batch_rollout`.
    """
    def step(x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        controls = np.repeat(u[:, None, :], substeps, axis=1)
        return np.asarray(twin.batch_rollout(x, controls))[:, -1]

    return step
