r"""The balance controller of the synergies (thesis Sec. 6.3.2, Fig. 6.9, eqs. (6.5)-(6.7)).

Per direction ``d`` and control step ``dt`` (8 ms in the thesis), with the measured CoP ``y_d``
relative to the polygon's centre [m] and the reference ``y~_d`` [m]:

.. math:: e_d = \tilde y_d - y_d \quad (6.6), \qquad
          \dot s_d = K_P e_d + K_D \frac{e_d - e_d^-}{dt} \quad (6.7,\ K_I = 0), \qquad
          s_d \leftarrow \mathrm{clip}(s_d + \dot s_d \, dt, -1, 1),

the integrator being the plant's own (eq. (6.5)); then ``q* = q_init + dq_x(s_x) + dq_y(s_y)``
goes to the position servos. The two loops are independent.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.synergies.kinematic.polygon import check_synergy_parameters
from ocskills.movement.synergies.kinematic.synergies import KinematicSynergies


class Gains(NamedTuple):
    """PD gains of eq. (6.7), the same for both loops.

    Attributes
    ----------
    kp : float
        ``K_P`` [1/(m s)]: parameter rate per metre of CoP error.
    kd : float
        ``K_D`` [1/m]: parameter rate per metre-per-second of error rate.
    """

    kp: float
    kd: float


def synergy_rate(error: ArrayLike, previous: ArrayLike, dt: float, gains: Gains) -> FloatArray:
    """``s_dot`` (2,) [1/s] of eq. (6.7) with ``K_I = 0`` (backward-difference derivative).

    Parameters
    ----------
    error, previous : array_like, shape (2,)
        Error ``e`` [m] now and one control step earlier.
    dt : float
        Control step [s].
    gains : Gains
        ``K_P``, ``K_D``.
    """
    e = check_array("error", error, (2,))
    e_prev = check_array("previous", previous, (2,))
    return np.asarray(gains.kp * e + gains.kd * (e - e_prev) / dt, dtype=float)


def step_parameters(s: FloatArray, error: FloatArray, previous: FloatArray, dt: float,
                    gains: Gains) -> FloatArray:
    """``clip(s + s_dot dt, -1, 1)`` (2,) with ``s_dot`` of :func:`synergy_rate`."""
    return np.asarray(np.clip(s + synergy_rate(error, previous, dt, gains) * dt, -1.0, 1.0),
                      dtype=float)


def check_loop(gains: Gains, dt: float) -> None:
    """Raise :class:`ConfigError` unless the gains are finite and >= 0 and ``dt`` [s] > 0."""
    if not (gains.kp >= 0 and gains.kd >= 0 and np.isfinite(gains.kp + gains.kd)):
        raise ConfigError(f"gains must be finite and >= 0, got {gains}")
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"control step must be > 0 [s], got {dt}")


class ParameterLoop(ABC):
    """The two PD loops of eq. (6.7) on ``s`` and its integration; subclasses map ``s`` to joints.

    Parameters
    ----------
    gains : Gains
        ``K_P`` [1/(m s)], ``K_D`` [1/m], >= 0.
    dt : float
        Control step [s], > 0.
    s0 : array_like, shape (2,)
        Initial parameters, in [-1, 1].
    """

    def __init__(self, gains: Gains, dt: float, s0: ArrayLike = (0.0, 0.0)) -> None:
        check_loop(gains, dt)
        self.gains = gains
        self.dt = float(dt)
        self.s = check_synergy_parameters(check_array("s0", s0, (2,)), "s0").copy()
        self._previous: FloatArray | None = None

    @abstractmethod
    def targets(self, s: FloatArray) -> FloatArray:
        """Joint targets (n,) [rad] of the parameters ``s`` (2,)."""

    def update(self, cop: ArrayLike, reference: ArrayLike) -> FloatArray:
        """One control step: the joint targets (n,) [rad] for the measured ``cop`` (2,) [m].

        ``cop`` and ``reference`` (2,) are relative to the polygon's centre [m].
        """
        error = check_array("reference", reference, (2,)) - check_array("cop", cop, (2,))
        previous = error if self._previous is None else self._previous
        self._previous = error
        self.s = step_parameters(self.s, error, previous, self.dt, self.gains)
        return self.targets(self.s)


class BalanceController(ParameterLoop):
    """Two independent PD loops on the synergy parameters (see the module docstring).

    Parameters
    ----------
    synergies : KinematicSynergies
        ``Phi_x`` and ``Phi_y``.
    gains : Gains
        ``K_P`` [1/(m s)], ``K_D`` [1/m], >= 0.
    dt : float
        Control step [s], > 0.
    s0 : array_like, shape (2,)
        Initial parameters, in [-1, 1].
    """

    def __init__(self, synergies: KinematicSynergies, gains: Gains, dt: float,
                 s0: ArrayLike = (0.0, 0.0)) -> None:
        super().__init__(gains, dt, s0)
        self.synergies = synergies

    def targets(self, s: FloatArray) -> FloatArray:
        """The look-up ``q_init + dq_x(s_x) + dq_y(s_y)`` (n,) [rad]."""
        return self.synergies.joint_targets(s)
