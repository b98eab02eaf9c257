"""The small interfaces the layers talk through.

A controller depends on :class:`Dynamics` and :class:`Cost`, a learner on :class:`Task` and
:class:`Policy`; none of them depends on CasADi or MuJoCo. Notation: state ``x`` (``n_x``),
control ``u`` (``n_u``), time index ``t``, time step ``dt`` [s].
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ocskills.core.records import Trajectory
from ocskills.core.types import FloatArray


@runtime_checkable
class Dynamics(Protocol):
    """Discrete-time dynamics ``x_{t+1} = f(x_t, u_t)`` with exact first derivatives.

    ``step`` and ``jacobians`` accept a single point (``x`` shape (n_x,)) or a batch
    (shape (N, n_x) with ``u`` shape (N, n_u)) and return matching leading axes.
    """

    @property
    def n_x(self) -> int:
        """State dimension."""
        ...

    @property
    def n_u(self) -> int:
        """Control dimension."""
        ...

    @property
    def dt(self) -> float:
        """Time step [s]."""
        ...

    def step(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Next state ``f(x, u)``, shape like ``x``."""
        ...

    def jacobians(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``A = df/dx`` (…, n_x, n_x) and ``B = df/du`` (…, n_x, n_u) at ``(x, u)``."""
        ...


@runtime_checkable
class Cost(Protocol):
    """Additive trajectory cost ``sum_t c(x_t, u_t, t) + c_T(x_T)``."""

    def stage(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """Cost of step ``t``."""
        ...

    def final(self, x: FloatArray) -> float:
        """Cost of the final state."""
        ...


@runtime_checkable
class Policy(Protocol):
    """A (possibly time-varying) feedback law ``u_t = pi(x_t, t)``."""

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Control for state ``x`` at step ``t``, shape (n_u,)."""
        ...


@runtime_checkable
class AffinePolicy(Protocol):
    """A time-varying affine law ``u_t = clip(k_t + K_t x_t, u_low, u_high)``, ``t = 0 .. T-1``.

    Steps past the horizon reuse the last gains. Batched roll-outs evaluate it on many states at
    once (:func:`~ocskills.core.rollout.simulate`).
    """

    @property
    def K(self) -> FloatArray:
        """Feedback gains, shape (T, n_u, n_x)."""
        ...

    @property
    def k(self) -> FloatArray:
        """Affine terms, shape (T, n_u)."""
        ...

    @property
    def u_low(self) -> FloatArray:
        """Lower control bounds (n_u,) (``-inf`` for none)."""
        ...

    @property
    def u_high(self) -> FloatArray:
        """Upper control bounds (n_u,) (``inf`` for none)."""
        ...


class Simulator(Protocol):
    """A stateful simulator that a roll-out can drive (e.g. a MuJoCo twin)."""

    def reset(self, x: FloatArray) -> None:
        """Set the state ``x`` (n_x,)."""
        ...

    def step(self, u: FloatArray) -> FloatArray:
        """Apply ``u`` for one control step and return the next state (n_x,)."""
        ...


@runtime_checkable
class Task(Protocol):
    """An episodic task: dynamics, costs, initial state or context distribution, termination.

    ``horizon`` is the number of control steps of a full episode. ``control_noise_std`` is the
    standard deviation of the additive Gaussian control noise (0 for a noise-free task).
    """

    name: str

    @property
    def dynamics(self) -> Dynamics:
        """The task's model dynamics."""
        ...

    @property
    def horizon(self) -> int:
        """Steps of a full episode."""
        ...

    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper control bounds, each shape (n_u,)."""
        ...

    @property
    def control_noise_std(self) -> FloatArray:
        """Standard deviation of the additive control noise, shape (n_u,)."""
        ...

    def sample_context(self, rng: np.random.Generator) -> FloatArray | None:
        """Draw a context ``s^0`` (push force, target, ...), or ``None`` for a fixed task."""
        ...

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """Initial state for an episode, given the context."""
        ...

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """Immediate cost ``c(x_t, u_t, t)`` (a negative reward)."""
        ...

    def extrinsic_cost(self, trajectory: Trajectory) -> float:
        """Whole-trajectory cost ``C(tau)``; the summed step costs where the thesis gives none."""
        ...

    def terminated(self, x: FloatArray) -> bool:
        """Whether ``x`` ends the episode (fallen, goal reached, ...)."""
        ...
