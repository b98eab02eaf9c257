r"""Trajectory tracking controllers of ch. 5.2.6: PD control and inverse dynamics control.

A desired trajectory :math:`\langle y_t, \dot y_t\rangle` (optionally with accelerations
:math:`\ddot y_t`) is followed by one of two feedback laws on the state ``x = [q, qd]``:

- the linear PD controller (ch. 5.2.6)

  .. math:: u_t = K_{pos} (y_t - q_t) + K_{vel} (\dot y_t - \dot q_t),

  with diagonal gains ``K = diag(k)`` on the actuated joints' errors as the thesis simplifies;
- inverse dynamics control, eq. (5.1), with the joint-space PD law for the desired acceleration

  .. math:: z_t = \operatorname{diag}(k_{pos})(y_t - q_t)
                  + \operatorname{diag}(k_{vel})(\dot y_t - \dot q_t) \;[+\, \ddot y_t],
            \qquad u_t = B(q_t) z_t + n(q_t, \dot q_t).

For an underactuated robot (joint torques ``tau = S u`` with an ``n_q x n_u`` actuation matrix
``S``), eq. (5.1) has no exact solution; :func:`inverse_dynamics_torque` then returns the
controls whose accelerations are closest to ``z`` (weighted least squares,
``min_u ||B^-1 (S u - n) - z||_W^2``), which is eq. (5.1) whenever ``S`` is invertible. The
torque-limited version of the same problem is the QP of :mod:`ocskills.control.tracking.id_qp`.

Units: angles [rad], velocities [rad/s], accelerations [rad/s^2], torques [Nm]; ``k_pos``
[Nm/rad] (PD) or [1/s^2] (inverse dynamics), ``k_vel`` [Nm s/rad] or [1/s].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.tracking.gains import (
    acceleration_weight,
    actuation_argument,
    actuation_matrix,
    bound_vector,
    control_bounds,
    gain_vector,
    pd_gain_matrix,
    split_state,
)
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array

__all__ = [
    "AccelerationTracker",
    "DesiredTrajectory",
    "InverseDynamicsPolicy",
    "PDPolicy",
    "RigidBodyModel",
    "acceleration_weight",
    "bound_vector",
    "control_bounds",
    "gain_vector",
    "inverse_dynamics_torque",
    "pd_acceleration",
    "pd_gain_matrix",
    "pd_torque",
    "split_state",
]


class RigidBodyModel(Protocol):
    """What the tracking controllers need of a model (``SymbolicModel``, ``PinocchioModel``).

    ``mass_matrix(q)`` (n_q, n_q) [kg m^2], ``bias(q, qd) = n(q, qd)`` (n_q,) [Nm] and the
    actuation matrix ``S`` (n_q, n_u) with joint torques ``tau = S u``.
    """

    @property
    def actuation_matrix(self) -> FloatArray:
        """``S`` (n_q, n_u)."""
        ...

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """``B(q)`` (n_q, n_q)."""
        ...

    def bias(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """``n(q, qd)`` (n_q,)."""
        ...


@dataclass(frozen=True)
class DesiredTrajectory:
    """A desired joint trajectory ``y_t, yd_t`` (and optionally ``ydd_t``), t = 0 .. T.

    Attributes
    ----------
    y : ndarray, shape (T + 1, n_q)
        Desired positions [rad].
    yd : ndarray, shape (T + 1, n_q)
        Desired velocities [rad/s].
    ydd : ndarray, shape (T + 1, n_q) or None
        Desired accelerations [rad/s^2] (feed-forward of inverse dynamics control).

    Steps past ``T`` hold the last row (as :class:`~ocskills.control.plan.Plan` policies do).
    """

    y: FloatArray
    yd: FloatArray
    ydd: FloatArray | None = None

    def __post_init__(self) -> None:
        y = check_array("y", self.y, ndim=2)
        if y.shape[0] < 1 or y.shape[1] < 1:
            raise ShapeError("y", (None, None), y.shape)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "yd", check_array("yd", self.yd, y.shape))
        if self.ydd is not None:
            object.__setattr__(self, "ydd", check_array("ydd", self.ydd, y.shape))

    @classmethod
    def from_positions(
        cls, y: ArrayLike, dt: float, with_acceleration: bool = True
    ) -> DesiredTrajectory:
        """Velocities (and accelerations) of ``y`` (T + 1, n_q) by central differences.

        ``yd = gradient(y) / dt`` (second-order accurate, one-sided at the ends), ``ydd`` the same
        applied to ``yd``; ``dt`` [s].
        """
        ya = check_array("y", y, ndim=2)
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a positive time step [s], got {dt}")
        if ya.shape[0] < 3:
            raise ConfigError(
                f"y needs at least 3 rows (time steps) to differentiate, got {ya.shape[0]}"
            )
        yd = np.gradient(ya, float(dt), axis=0, edge_order=2)
        ydd = np.gradient(yd, float(dt), axis=0, edge_order=2) if with_acceleration else None
        return cls(ya, yd, ydd)

    @property
    def n_q(self) -> int:
        """Number of joints."""
        return int(self.y.shape[1])

    @property
    def horizon(self) -> int:
        """``T`` (the trajectory has ``T + 1`` rows)."""
        return int(self.y.shape[0]) - 1

    def at(self, t: int) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """``(y_t, yd_t, ydd_t)``; the last row for ``t > T``."""
        if isinstance(t, bool) or not isinstance(t, int | np.integer) or t < 0:
            raise ConfigError(f"time step must be a non-negative integer, got {t!r}")
        i = min(int(t), self.horizon)
        return self.y[i], self.yd[i], None if self.ydd is None else self.ydd[i]


# -- pure laws --------------------------------------------------------------------------------
def pd_torque(
    q: FloatArray, qd: FloatArray, y: FloatArray, yd: FloatArray,
    K_pos: FloatArray, K_vel: FloatArray,
) -> FloatArray:
    """``u = K_pos (y - q) + K_vel (yd - qd)`` (n_u,) [Nm] with gains (n_u, n_q) (ch. 5.2.6)."""
    return np.asarray(K_pos @ (y - q) + K_vel @ (yd - qd))


def pd_acceleration(
    q: FloatArray, qd: FloatArray, y: FloatArray, yd: FloatArray,
    k_pos: FloatArray, k_vel: FloatArray, ydd: FloatArray | None = None,
) -> FloatArray:
    """``z = diag(k_pos)(y - q) + diag(k_vel)(yd - qd) [+ ydd]`` (n_q,) [rad/s^2]."""
    z = k_pos * (y - q) + k_vel * (yd - qd)
    return np.asarray(z if ydd is None else z + ydd)


def inverse_dynamics_torque(
    M: ArrayLike,
    n: ArrayLike,
    z: ArrayLike,
    S: ArrayLike | None = None,
    weight: ArrayLike | None = None,
) -> FloatArray:
    r"""Controls that realise the acceleration ``z``: eq. (5.1), ``u = B(q) z + n(q, qd)``.

    Parameters
    ----------
    M : array_like, shape (n_q, n_q)
        Mass matrix ``B(q)`` [kg m^2], symmetric positive definite.
    n : array_like, shape (n_q,)
        Bias forces ``n(q, qd)`` (Coriolis, centrifugal, gravity) [Nm].
    z : array_like, shape (n_q,)
        Desired joint accelerations [rad/s^2].
    S : array_like, shape (n_q, n_u), optional
        Actuation matrix (``tau = S u``); identity by default.
    weight : array_like, shape (n_q,) or (n_q, n_q), optional
        Acceleration weight ``W`` (used only when ``S`` is not invertible).

    Returns
    -------
    ndarray, shape (n_u,)
        ``S^-1 (M z + n)`` for invertible ``S``; otherwise the weighted least-squares solution
        ``argmin_u ||M^-1 (S u - n) - z||_W^2 = (A^T W A)^-1 A^T W (z + M^-1 n)`` with
        ``A = M^-1 S``.

    Raises
    ------
    ShapeError, NonFiniteError
        Bad shapes or entries.
    ConfigError
        If ``S`` has no column or does not have full column rank, or ``W`` is not positive
        semi-definite.
    """
    Ma = check_array("M", M, ndim=2)
    nq = Ma.shape[0]
    Ma = check_array("M", Ma, (nq, nq))
    na = check_array("n", n, (nq,))
    za = check_array("z", z, (nq,))
    Sa = actuation_argument(S, nq)
    tau = Ma @ za + na
    if Sa.shape[1] == nq and np.linalg.matrix_rank(Sa) == nq:
        return np.asarray(np.linalg.solve(Sa, tau))
    A = np.linalg.solve(Ma, Sa)
    W = acceleration_weight(weight, nq)
    H = A.T @ W @ A
    if np.linalg.matrix_rank(H) < Sa.shape[1]:
        raise ConfigError(
            "the actuation matrix S (with the weight W) must have full column rank for a unique "
            f"inverse dynamics solution; rank {np.linalg.matrix_rank(H)} < n_u = {Sa.shape[1]}"
        )
    return np.asarray(np.linalg.solve(H, A.T @ W @ (za + np.linalg.solve(Ma, na))))


# -- policies ----------------------------------------------------------------------------------
class PDPolicy:
    """Linear PD tracking controller ``u_t = K_pos (y_t - q_t) + K_vel (yd_t - qd_t)``.

    Parameters
    ----------
    trajectory : DesiredTrajectory
        ``y``, ``yd`` (T + 1, n_q).
    k_pos, k_vel : float, array_like (n_u,) or (n_u, n_q)
        Gains [Nm/rad], [Nm s/rad]: diagonal on the actuated joints' errors (scalar or vector),
        or full matrices.
    actuated : sequence of int, optional
        Indices of the actuated joints in ``q`` (default: all joints).
    u_low, u_high : float or array_like (n_u,), optional
        Clip the controls to these torque limits [Nm] (default: no clipping).
    """

    def __init__(
        self,
        trajectory: DesiredTrajectory,
        k_pos: ArrayLike,
        k_vel: ArrayLike,
        actuated: Sequence[int] | None = None,
        u_low: ArrayLike | None = None,
        u_high: ArrayLike | None = None,
    ) -> None:
        n_q = trajectory.n_q
        act = tuple(range(n_q)) if actuated is None else tuple(int(i) for i in actuated)
        if not act or len(set(act)) != len(act) or any(i < 0 or i >= n_q for i in act):
            raise ConfigError(
                f"actuated must list distinct joint indices in 0..{n_q - 1}, got {actuated!r}"
            )
        self.trajectory = trajectory
        self.actuated = act
        self.K_pos = pd_gain_matrix(k_pos, n_q, act)
        self.K_vel = pd_gain_matrix(k_vel, n_q, act)
        self.u_low, self.u_high = control_bounds(u_low, u_high, len(act))

    @property
    def n_u(self) -> int:
        """Number of controls."""
        return len(self.actuated)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Torques (n_u,) [Nm] at state ``x = [q, qd]`` (2 n_q,) and step ``t``."""
        q, qd = split_state(x, self.trajectory.n_q)
        y, yd, _ = self.trajectory.at(t)
        u = pd_torque(q, qd, y, yd, self.K_pos, self.K_vel)
        return np.clip(u, self.u_low, self.u_high)


class AccelerationTracker:
    """Model, gains and PD law of the inverse-dynamics tracking policies (ch. 5.2.6).

    The part :class:`InverseDynamicsPolicy` and
    :class:`~ocskills.control.tracking.id_qp.ConstrainedInverseDynamicsPolicy` share: the desired
    acceleration ``z_t = diag(k_pos)(y_t - q_t) + diag(k_vel)(yd_t - qd_t) [+ ydd_t]``.

    Parameters
    ----------
    model : RigidBodyModel
        Gives ``mass_matrix(q)``, ``bias(q, qd)`` and ``actuation_matrix``.
    trajectory : DesiredTrajectory
        Desired ``y``, ``yd`` (and ``ydd``), each (T + 1, n_q).
    k_pos, k_vel : float or array_like (n_q,)
        Diagonal acceleration gains [1/s^2], [1/s] on every joint.
    feedforward : bool
        Add ``ydd_t`` to ``z_t`` (requires ``trajectory.ydd``).
    weight : array_like (n_q,) or (n_q, n_q), optional
        Acceleration weight ``W`` (identity by default).

    Raises
    ------
    ShapeError
        If the model's actuation matrix does not have ``n_q`` rows, or a gain has the wrong
        size.
    ConfigError
        ``feedforward`` without ``trajectory.ydd``, or ``W`` not positive semi-definite.
    """

    def __init__(
        self,
        model: RigidBodyModel,
        trajectory: DesiredTrajectory,
        k_pos: ArrayLike,
        k_vel: ArrayLike,
        feedforward: bool = True,
        weight: ArrayLike | None = None,
    ) -> None:
        n_q = trajectory.n_q
        S = actuation_matrix(model, n_q)
        if feedforward and trajectory.ydd is None:
            raise ConfigError(
                "feedforward=True needs desired accelerations: build the trajectory with ydd "
                "(e.g. DesiredTrajectory.from_positions) or pass feedforward=False"
            )
        self.model = model
        self.trajectory = trajectory
        self.S = S
        self.k_pos = gain_vector("k_pos", k_pos, n_q)
        self.k_vel = gain_vector("k_vel", k_vel, n_q)
        self.feedforward = bool(feedforward)
        self.weight = acceleration_weight(weight, n_q)

    @property
    def n_u(self) -> int:
        """Number of controls."""
        return int(self.S.shape[1])

    def desired_acceleration(self, x: FloatArray, t: int) -> FloatArray:
        """``z_t`` (n_q,) [rad/s^2] at state ``x`` and step ``t``."""
        q, qd = split_state(x, self.trajectory.n_q)
        y, yd, ydd = self.trajectory.at(t)
        return pd_acceleration(q, qd, y, yd, self.k_pos, self.k_vel,
                               ydd if self.feedforward else None)


class InverseDynamicsPolicy(AccelerationTracker):
    """Inverse dynamics tracking control, eq. (5.1): ``u_t = B(q_t) z_t + n(q_t, qd_t)``.

    ``z_t = diag(k_pos)(y_t - q_t) + diag(k_vel)(yd_t - qd_t) + ydd_t`` (the feed-forward
    ``ydd_t`` only when ``feedforward`` and the trajectory has accelerations). Underactuated
    models use the least-squares solution of :func:`inverse_dynamics_torque`.

    Parameters
    ----------
    model, trajectory, k_pos, k_vel, feedforward, weight
        As for :class:`AccelerationTracker` (``weight`` is used for underactuated models).
    u_low, u_high : float or array_like (n_u,), optional
        Clip the torques [Nm] (the QP of :mod:`~ocskills.control.tracking.id_qp` respects them
        instead).
    """

    def __init__(
        self,
        model: RigidBodyModel,
        trajectory: DesiredTrajectory,
        k_pos: ArrayLike,
        k_vel: ArrayLike,
        feedforward: bool = True,
        weight: ArrayLike | None = None,
        u_low: ArrayLike | None = None,
        u_high: ArrayLike | None = None,
    ) -> None:
        super().__init__(model, trajectory, k_pos, k_vel, feedforward, weight)
        self.u_low, self.u_high = control_bounds(u_low, u_high, self.n_u)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Torques (n_u,) [Nm] of eq. (5.1) at state ``x = [q, qd]`` and step ``t``."""
        q, qd = split_state(x, self.trajectory.n_q)
        z = self.desired_acceleration(x, t)
        u = inverse_dynamics_torque(
            self.model.mass_matrix(q), self.model.bias(q, qd), z, self.S, self.weight
        )
        return np.clip(u, self.u_low, self.u_high)
