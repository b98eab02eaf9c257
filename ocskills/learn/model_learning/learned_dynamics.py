r"""A dynamics model learned by locally weighted regression (ch. 8.2.3), usable by AICO/iLQG.

:class:`LwrDynamics` implements the :class:`~ocskills.core.protocols.Dynamics` protocol with

.. math:: \dot x = \hat f(x, u) \;\text{(LWR on samples } ([x_t, u_t], \dot x_t)\text{)}, \qquad
          x_{t+1} = x_t + dt\, \hat f(x_t, u_t) \quad \text{(explicit Euler, one step)},

.. math:: A = I + dt\, \partial \hat f / \partial x, \qquad B = dt\, \partial \hat f / \partial u,

a learned model of ``f_Dyn`` in eq. (8.1). The derivatives are the slopes of the local linear
fits (:func:`~ocskills.learn.regression.lwr.lwr_predict`), as LWR defines them; they are not
the exact derivative of ``step`` (which would also differentiate the kernel weights). Both agree
on linear data and converge to the true Jacobians as the data densify (see the tests).
With the default forward-difference targets ``(x_{t+1} - x_t) / dt``
(:mod:`~ocskills.learn.model_learning.buffer`) the Euler step is the learned one-step map
itself, consistent with the data's ``dt``.

Queries away from the data fall back smoothly to the global linear least-squares model of all
samples (the ridge prior of the local fits): predictions are always finite. With no data at all,
``step``/``jacobians`` raise :class:`~ocskills.core.exceptions.ConfigError`.

Model learning runs in parallel with policy search (ch. 8.2.4): add each executed trajectory
with :meth:`LwrDynamics.add_trajectory`, or refit from a shared buffer with
:meth:`LwrDynamics.update`. The fitted model only changes on these calls, so every parameter
sample of one search iteration plans on the same model, as in the thesis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.records import Trajectory
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.model_learning.buffer import DEFAULT_CAPACITY, SampleBuffer
from ocskills.learn.regression.lwr import (
    DEFAULT_RIDGE,
    DEFAULT_WEIGHT_CUTOFF,
    LwrIndex,
    LwrPrediction,
    build_index,
    check_bandwidth,
    cutoff_radius,
    default_neighbours,
    lwr_predict,
)


class LwrDynamics:
    """Discrete dynamics ``x' = x + dt f_hat(x, u)`` with ``f_hat`` learned by LWR.

    Parameters
    ----------
    n_x, n_u : int
        State and control dimensions.
    dt : float
        Time step of the model [s] (use the time step the data were recorded with).
    bandwidth : float or array_like, shape (n_x + n_u,)
        Kernel bandwidth per input ``[x, u]`` in the inputs' units, ``D = diag(1 / h^2)``.
        A few percent to ~20 % of each input's range is a good start
        (:func:`~ocskills.learn.regression.lwr.suggest_bandwidth`).
    capacity : int
        FIFO buffer size (default 1e5, as in the thesis).
    neighbours : int, optional
        ``k`` nearest neighbours per local fit (default ``max(50, 5 (n_x + n_u + 1))``).
    weight_cutoff : float
        Kernel weights below this are ignored (default 1e-6).
    ridge : float
        Ridge ``lambda`` of the local fits towards the global linear model (default 1e-3).
    """

    def __init__(
        self,
        n_x: int,
        n_u: int,
        dt: float,
        bandwidth: ArrayLike,
        *,
        capacity: int = DEFAULT_CAPACITY,
        neighbours: int | None = None,
        weight_cutoff: float = DEFAULT_WEIGHT_CUTOFF,
        ridge: float = DEFAULT_RIDGE,
    ) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"time step dt must be a positive finite number [s], got {dt}")
        self.buffer = SampleBuffer(n_x, n_u, capacity)
        self._dt = float(dt)
        self.bandwidth = check_bandwidth(bandwidth, self.buffer.n_x + self.buffer.n_u)
        d = self.bandwidth.shape[0]
        self.neighbours = default_neighbours(d) if neighbours is None else int(neighbours)
        if self.neighbours < 1:
            raise ConfigError(f"neighbours must be >= 1, got {neighbours}")
        cutoff_radius(weight_cutoff)  # validates
        if not (np.isfinite(ridge) and ridge > 0):
            raise ConfigError(f"ridge must be a positive finite number, got {ridge}")
        self.weight_cutoff, self.ridge = float(weight_cutoff), float(ridge)
        self._index: LwrIndex | None = None
        self._cache: tuple[FloatArray, LwrPrediction] | None = None  # last query (step + jac)

    # -- protocol ---------------------------------------------------------------------
    @property
    def n_x(self) -> int:
        """State dimension."""
        return self.buffer.n_x

    @property
    def n_u(self) -> int:
        """Control dimension."""
        return self.buffer.n_u

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return self._dt

    def step(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Next state ``x + dt f_hat(x, u)``; ``x`` (n_x,) or (N, n_x), ``u`` matching."""
        z, batched = self._inputs(x, u)
        res = z[:, : self.n_x] + self._dt * self._predict(z).value
        return res if batched else res[0]

    def jacobians(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``A = I + dt df_hat/dx`` (…, n_x, n_x), ``B = dt df_hat/du`` (…, n_x, n_u)."""
        z, batched = self._inputs(x, u)
        jac = self._predict(z).jacobian
        A = np.eye(self.n_x) + self._dt * jac[:, :, : self.n_x]
        B = self._dt * jac[:, :, self.n_x :]
        return (A, B) if batched else (A[0], B[0])

    # -- extras -----------------------------------------------------------------------
    def continuous(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Learned time derivative ``f_hat(x, u)`` [state units / s], shaped like ``x``."""
        z, batched = self._inputs(x, u)
        res = self._predict(z).value.copy()
        return res if batched else res[0]

    def local_fit(self, x: FloatArray, u: FloatArray) -> LwrPrediction:
        """Raw LWR output at a batch ``x`` (N, n_x), ``u`` (N, n_u): value, Jacobian, support."""
        z, _ = self._inputs(np.atleast_2d(x), np.atleast_2d(u))
        pred = self._predict(z)
        return LwrPrediction(pred.value.copy(), pred.jacobian.copy(), pred.weight_sum.copy())

    @property
    def n_samples(self) -> int:
        """Samples the current fit uses (0 before any data)."""
        return 0 if self._index is None else self._index.n_samples

    # -- learning ---------------------------------------------------------------------
    def add_trajectory(
        self,
        trajectory: Trajectory,
        x_dot: ArrayLike | None = None,
        method: str = "forward",
        *,
        refit: bool = True,
    ) -> None:
        """Append a trajectory's transitions to the model's buffer and refit.

        See :meth:`SampleBuffer.add_trajectory` for ``x_dot`` and ``method``. With
        ``refit=False`` the model keeps its current fit until :meth:`refit` (or the next
        refitting call), e.g. to add a batch of roll-outs once per search iteration.
        """
        if not np.isclose(float(trajectory.dt), self._dt, rtol=1e-9, atol=0.0):
            raise ConfigError(
                f"trajectory dt={trajectory.dt} s differs from the model dt={self._dt} s"
            )
        self.buffer.add_trajectory(trajectory, x_dot=x_dot, method=method)
        if refit:
            self.refit()

    def add_samples(
        self, x: ArrayLike, u: ArrayLike, x_dot: ArrayLike, *, refit: bool = True
    ) -> None:
        """Append samples ``x`` (N, n_x), ``u`` (N, n_u), ``x_dot`` (N, n_x) and refit."""
        self.buffer.add(x, u, x_dot)
        if refit:
            self.refit()

    def update(self, buffer: SampleBuffer | None = None) -> None:
        """Refit on a snapshot of ``buffer`` (replacing the model's data), or on its own buffer.

        Raises
        ------
        ConfigError
            If the buffer's dimensions differ from the model's.
        """
        if buffer is not None:
            if (buffer.n_x, buffer.n_u) != (self.n_x, self.n_u):
                raise ConfigError(
                    f"buffer has n_x={buffer.n_x}, n_u={buffer.n_u}; "
                    f"the model needs n_x={self.n_x}, n_u={self.n_u}"
                )
            own = SampleBuffer(self.n_x, self.n_u, self.buffer.capacity)
            own.add(buffer.inputs[:, : self.n_x], buffer.inputs[:, self.n_x :], buffer.targets)
            self.buffer = own
        self.refit()

    def refit(self) -> None:
        """Rebuild the KD-tree and global linear prior from the buffer (no-op when empty)."""
        self._cache = None
        if len(self.buffer) == 0:
            self._index = None
            return
        self._index = build_index(self.buffer.inputs, self.buffer.targets, self.bandwidth)

    # -- internals --------------------------------------------------------------------
    def _inputs(self, x: FloatArray, u: FloatArray) -> tuple[FloatArray, bool]:
        xa = np.asarray(x, dtype=np.float64)
        batched = xa.ndim == 2
        if batched:
            xa = check_array("x", xa, (None, self.n_x))
            ua = check_array("u", u, (xa.shape[0], self.n_u))
        else:
            xa = check_array("x", xa, (self.n_x,))[None]
            ua = check_array("u", u, (self.n_u,))[None]
        return np.concatenate([xa, ua], axis=1), batched

    def _predict(self, z: FloatArray) -> LwrPrediction:
        if self._index is None:
            raise ConfigError(
                "the LWR dynamics model has no data; call add_trajectory, add_samples or "
                "update(buffer) before step/jacobians"
            )
        if self._cache is not None and np.array_equal(self._cache[0], z):
            return self._cache[1]  # planners call step and jacobians at the same points
        pred = lwr_predict(
            self._index, z, k=self.neighbours, weight_cutoff=self.weight_cutoff, ridge=self.ridge
        )
        self._cache = (z.copy(), pred)
        return pred
