r"""First-in-first-out buffer of dynamics samples ``([x_t, u_t], x_dot_t)`` (ch. 8.2.3).

The thesis limits the LWR data set to ``1e5`` points in a FIFO queue, because the cost of LWR
grows with the data. :class:`SampleBuffer` is a ring buffer of fixed capacity: appending more
samples than fit drops the oldest ones. Whole trajectories are appended in one vectorised call.

Velocity targets from a trajectory (``method``):

``"forward"`` (default)
    ``x_dot_t = (x_{t+1} - x_t) / dt`` for ``t = 0 .. T-1``, paired with the control ``u_t``
    that was held over ``[t dt, (t + 1) dt]``. This is the target that makes the learned
    discrete model ``x_{t+1} = x_t + dt f_hat(x_t, u_t)``
    (:class:`~ocskills.learn.model_learning.learned_dynamics.LwrDynamics`) reproduce every
    recorded transition exactly, whatever integrator or simulator produced the data; it is the
    one-step map the planner needs, not an estimate of the instantaneous derivative.
``"central"``
    ``x_dot_t = (x_{t+1} - x_{t-1}) / (2 dt)`` for ``t >= 1`` (forward difference at ``t = 0``):
    a second-order estimate of the instantaneous ``x_dot(t dt)`` for smooth trajectories, but it
    straddles two control intervals, so it is biased where the control jumps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.records import Trajectory
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: Default capacity, as in the thesis (ch. 8.2.3).
DEFAULT_CAPACITY = 100_000
_METHODS = ("forward", "central")


def finite_difference_velocities(
    states: ArrayLike, dt: float, method: str = "forward"
) -> FloatArray:
    """Velocity targets ``x_dot_t``, ``t = 0 .. T-1``, from states ``x_0 .. x_T``.

    Parameters
    ----------
    states : array_like, shape (T + 1, n_x)
    dt : float
        Time step [s].
    method : {"forward", "central"}
        See the module docstring.

    Returns
    -------
    ndarray, shape (T, n_x)
        In state units per second.
    """
    if method not in _METHODS:
        raise UnknownNameError("finite-difference method", method, _METHODS)
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"time step dt must be a positive finite number [s], got {dt}")
    x = check_array("states", states, (None, None))
    fwd = np.diff(x, axis=0) / dt
    if method == "forward" or fwd.shape[0] < 2:
        return fwd
    out = fwd.copy()
    out[1:] = (x[2:] - x[:-2]) / (2.0 * dt)
    return out


class SampleBuffer:
    """Ring buffer of inputs ``z = [x, u]`` (n_x + n_u) and targets ``x_dot`` (n_x).

    Parameters
    ----------
    n_x, n_u : int
        State and control dimensions.
    capacity : int
        Maximum number of samples kept (default 1e5); the oldest are dropped first.

    Attributes
    ----------
    version : int
        Incremented on every change, so a model can tell whether it must refit.
    n_seen : int
        Total number of samples ever appended (including dropped ones).
    """

    def __init__(self, n_x: int, n_u: int, capacity: int = DEFAULT_CAPACITY) -> None:
        if int(n_x) < 1 or int(n_u) < 0:
            raise ConfigError(f"need n_x >= 1 and n_u >= 0, got n_x={n_x}, n_u={n_u}")
        if int(capacity) < 1:
            raise ConfigError(f"buffer capacity must be >= 1, got {capacity}")
        self.n_x, self.n_u, self.capacity = int(n_x), int(n_u), int(capacity)
        self._inputs = np.empty((self.capacity, self.n_x + self.n_u))
        self._targets = np.empty((self.capacity, self.n_x))
        self._size = 0
        self._next = 0  # slot of the next write
        self.version = 0
        self.n_seen = 0

    def __len__(self) -> int:
        return self._size

    @property
    def inputs(self) -> FloatArray:
        """Stored inputs ``[x, u]``, oldest first, shape (len, n_x + n_u) (a copy)."""
        return self._inputs[self._order()]

    @property
    def targets(self) -> FloatArray:
        """Stored targets ``x_dot``, oldest first, shape (len, n_x) (a copy)."""
        return self._targets[self._order()]

    def _order(self) -> NDArray[np.intp]:
        start = (self._next - self._size) % self.capacity
        return (start + np.arange(self._size)) % self.capacity

    def add(self, x: ArrayLike, u: ArrayLike, x_dot: ArrayLike) -> None:
        """Append samples ``x`` (N, n_x), ``u`` (N, n_u), ``x_dot`` (N, n_x) in time order."""
        xa = check_array("x", x, (None, self.n_x))
        n = xa.shape[0]
        ua = check_array("u", u, (n, self.n_u))
        ya = check_array("x_dot", x_dot, (n, self.n_x))
        self.n_seen += n
        self.version += 1
        if n >= self.capacity:  # only the newest `capacity` samples survive
            xa, ua, ya = xa[-self.capacity :], ua[-self.capacity :], ya[-self.capacity :]
            n = self.capacity
        slots = (self._next + np.arange(n)) % self.capacity
        self._inputs[slots, : self.n_x] = xa
        self._inputs[slots, self.n_x :] = ua
        self._targets[slots] = ya
        self._next = int((self._next + n) % self.capacity)
        self._size = min(self._size + n, self.capacity)

    def add_trajectory(
        self, trajectory: Trajectory, x_dot: ArrayLike | None = None, method: str = "forward"
    ) -> int:
        """Append the ``T`` transitions of a trajectory; returns ``T``.

        Parameters
        ----------
        trajectory : Trajectory
            States (T + 1, n_x), controls (T, n_u), ``dt`` [s].
        x_dot : array_like, shape (T, n_x), optional
            Measured velocities; if omitted, estimated by finite differences (``method``).
        method : {"forward", "central"}
            Finite-difference scheme (module docstring); ignored when ``x_dot`` is given.
        """
        states = check_array("trajectory.states", trajectory.states, (None, self.n_x))
        T = trajectory.n_steps
        if x_dot is None:
            x_dot = finite_difference_velocities(states, float(trajectory.dt), method)
        self.add(states[:T], trajectory.controls, x_dot)
        return T

    def clear(self) -> None:
        """Remove all samples."""
        self._size = 0
        self._next = 0
        self.version += 1

    def state_dict(self) -> dict[str, Any]:
        """Plain arrays and ints for a checkpoint (e.g. ``atomic_write_npz(path, **sd)``)."""
        return {
            "n_x": self.n_x,
            "n_u": self.n_u,
            "capacity": self.capacity,
            "n_seen": self.n_seen,
            "inputs": self.inputs,
            "targets": self.targets,
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> SampleBuffer:
        """Rebuild a buffer saved by :meth:`state_dict` (same contents, order and counters)."""
        try:
            buf = cls(int(state["n_x"]), int(state["n_u"]), int(state["capacity"]))
            inputs, targets, n_seen = state["inputs"], state["targets"], int(state["n_seen"])
        except KeyError as exc:
            raise ConfigError(f"buffer state is missing the entry {exc.args[0]!r}") from exc
        z = check_array("inputs", inputs, (None, buf.n_x + buf.n_u))
        buf.add(z[:, : buf.n_x], z[:, buf.n_x :], targets)
        buf.n_seen = n_seen
        return buf
