"""Discrete linear(-affine) dynamics ``x_{t+1} = A x_t + B u_t + c``, and random LQ problems.

The systems of every linear-quadratic check: planners are tested against the Riccati solution on
them (tests, the ``control-validation`` experiment, the benchmarks).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


class LinearDynamics:
    """``x_{t+1} = A x_t + B u_t + c`` implementing the Dynamics protocol (batched).

    Parameters
    ----------
    A : array_like, shape (n_x, n_x)
    B : array_like, shape (n_x, n_u)
    c : array_like, shape (n_x,), optional
        Affine term (default 0).
    dt : float
        Nominal time step [s] (only reported; the map is already discrete).
    """

    def __init__(
        self, A: ArrayLike, B: ArrayLike, c: ArrayLike | None = None, dt: float = 0.1
    ) -> None:
        self.A = check_array("A", A, ndim=2)
        n_x = self.A.shape[0]
        if self.A.shape != (n_x, n_x):
            raise ShapeError("A", (n_x, n_x), self.A.shape)
        self.B = check_array("B", B, (n_x, None))
        self.c = np.zeros(n_x) if c is None else check_array("c", c, (n_x,))
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a positive time step [s], got {dt}")
        self._dt = float(dt)

    @property
    def n_x(self) -> int:
        """State dimension."""
        return int(self.A.shape[0])

    @property
    def n_u(self) -> int:
        """Control dimension."""
        return int(self.B.shape[1])

    @property
    def dt(self) -> float:
        """Nominal time step [s]."""
        return self._dt

    def step(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """``A x + B u + c`` for one point or a batch."""
        return np.asarray(x) @ self.A.T + np.asarray(u) @ self.B.T + self.c

    def jacobians(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(A, B)``, repeated along a batch axis for batched inputs."""
        xa = np.asarray(x)
        if xa.ndim == 1:
            return self.A.copy(), self.B.copy()
        n = xa.shape[0]
        return (np.broadcast_to(self.A, (n, *self.A.shape)).copy(),
                np.broadcast_to(self.B, (n, *self.B.shape)).copy())


def random_lq_problem(
    seed: int, n_x: int = 4, n_u: int = 2, T: int = 20, unstable: bool = False
) -> tuple[LinearDynamics, QuadraticCost, FloatArray]:
    """Random affine system, time-varying :class:`QuadraticCost` and initial state.

    ``A`` has spectral radius 1.15 (``unstable``) or 0.9; ``Q_t = L L^T / n_x + 0.01 I`` and
    ``R_t = L L^T / n_u + 0.1 I`` with standard-normal ``L``; random references.
    """
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n_x, n_x))
    radius = np.max(np.abs(np.linalg.eigvals(M)))
    A = M * ((1.15 if unstable else 0.9) / radius)
    B = rng.standard_normal((n_x, n_u))
    c = 0.1 * rng.standard_normal(n_x)
    Ls = rng.standard_normal((T + 1, n_x, n_x))
    Q = np.einsum("tij,tkj->tik", Ls, Ls) / n_x + 0.01 * np.eye(n_x)
    Lr = rng.standard_normal((T, n_u, n_u))
    R = np.einsum("tij,tkj->tik", Lr, Lr) / n_u + 0.1 * np.eye(n_u)
    x_ref = rng.standard_normal((T + 1, n_x))
    u_ref = 0.3 * rng.standard_normal((T, n_u))
    cost = QuadraticCost(Q, R, T, x_ref=x_ref, u_ref=u_ref)
    return LinearDynamics(A, B, c), cost, rng.standard_normal(n_x)
