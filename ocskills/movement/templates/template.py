r"""A motion template ``m_p`` (ch. 5.2.3, Sec. 7.2) and its concrete forms of Table 7.1.

A template has a ``k_p``-dimensional parameter box ``W_p``, a parametrized policy
``u_p(s, t; w_p)`` with ``t`` the time since the template started [s], and a termination
``c_p(s, t; w_p)``: here the duration ``t >= d(w_p)`` or an optional state condition. A template
whose outcome depends on the last torque ``u_t`` of its predecessor has its state extended by
``u_t`` (:attr:`MotionTemplate.extends_state`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array, check_bounds, check_in_bounds
from ocskills.core.types import FloatArray
from ocskills.movement.templates.profiles import (
    START_READINGS,
    ascending_profile,
    descending_profile,
    height_from_last_torque,
    regulator_profile,
)
from ocskills.tasks.rigid import wrap_angle


class MotionTemplate(ABC):
    """Interface of a motion template: parameters, policy ``u_p(s, t; w)``, termination ``c_p``.

    Subclasses are frozen dataclasses with the fields ``name``, ``parameter_names``,
    ``lower`` and ``upper`` (the box ``W_p``, each (k_p,)).
    """

    name: str
    parameter_names: tuple[str, ...]
    lower: FloatArray
    upper: FloatArray
    #: The template's state is ``[s, u_t]`` (its outcome depends on the last torque).
    extends_state: bool = False
    #: The episode ends when the template terminates.
    ends_episode: bool = False

    @property
    def k(self) -> int:
        """Parameter dimension ``k_p``."""
        return len(self.parameter_names)

    def _check_box(self) -> None:
        lo, hi = check_bounds(f"template {self.name!r} parameters", self.lower, self.upper)
        if lo.shape != (self.k,):
            raise ConfigError(
                f"template {self.name!r}: {self.k} parameter names {self.parameter_names} but "
                f"bounds of shape {lo.shape}"
            )
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)

    def check_parameters(self, w: ArrayLike) -> FloatArray:
        """``w`` as an array (k_p,) inside ``W_p``.

        Raises
        ------
        ShapeError, NonFiniteError, BoundsError
            Wrong size, NaN, or an entry outside the box (the message names it).
        """
        return check_in_bounds(f"parameters of template {self.name!r}", w, self.lower, self.upper)

    @abstractmethod
    def torque(self, x: FloatArray, t: float, w: FloatArray, u_last: FloatArray) -> FloatArray:
        """``u_p(s, t; w)`` (n_u,) at state ``x``, time ``t`` [s] since the start, last torque."""

    @abstractmethod
    def duration(self, w: FloatArray) -> float:
        """Duration ``d`` [s] after which ``c_p`` holds."""

    def condition(self, x: FloatArray) -> bool:
        """State part of ``c_p``: the template stops early at ``x`` (never by default)."""
        return False

    def n_steps(self, w: FloatArray, dt: float) -> int:
        """Control steps of the template, ``max(1, round(d / dt))``."""
        return max(1, round(self.duration(w) / dt))


@dataclass(frozen=True)
class SigmoidTemplate(MotionTemplate):
    """A half peak of Table 7.1: the ascending (m1, m3) or descending (m0, m2, m4) profile.

    Parameters
    ----------
    name : str
        Template name.
    shape : {"ascending", "descending"}
        :func:`ascending_profile` or :func:`descending_profile`.
    sign : float
        +1 for a positive peak, -1 for a negative one (m3 = -m1).
    lower, upper : array_like, shape (k_p,)
        Box of ``(a, o, d)``, or of ``(o, d)`` when ``from_last_torque``; with ``n_joints = n >
        1`` a height and an offset per joint, ``(a1, o1, .., an, on, d)`` or ``(o1, .., on, d)``
        (Sec. 7.5.1.2: 5 and 3 parameters for the 2-link pendulum).
    from_last_torque : bool
        The height is given by the last torque ``u_t`` (m2, m4): parameters ``(o, d)`` and the
        state extended by ``u_t``; the sign then comes from ``u_t``.
    start_reading : {"start", "height"}
        How ``u_t`` gives the height (:func:`height_from_last_torque`).
    n_joints : int
        Controlled joints (one profile each, sharing the duration ``d``).
    """

    name: str
    shape: str
    sign: float
    lower: FloatArray
    upper: FloatArray
    from_last_torque: bool = False
    start_reading: str = "start"
    n_joints: int = 1
    parameter_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.n_joints < 1:
            raise ConfigError(f"template {self.name!r}: n_joints must be >= 1, got {self.n_joints}")
        if self.shape not in ("ascending", "descending"):
            raise ConfigError(f"shape must be 'ascending' or 'descending', got {self.shape!r}")
        if self.sign not in (1.0, -1.0):
            raise ConfigError(f"sign must be +1 or -1, got {self.sign}")
        if self.start_reading not in START_READINGS:
            raise ConfigError(
                f"unknown start reading {self.start_reading!r}; valid readings: "
                f"{', '.join(START_READINGS)}"
            )
        if self.n_joints == 1:
            names: tuple[str, ...] = ("o", "d") if self.from_last_torque else ("a", "o", "d")
        elif self.from_last_torque:
            names = (*(f"o{i + 1}" for i in range(self.n_joints)), "d")
        else:
            names = (*(f"{c}{i + 1}" for i in range(self.n_joints) for c in "ao"), "d")
        object.__setattr__(self, "parameter_names", names)
        object.__setattr__(self, "extends_state", self.from_last_torque)
        self._check_box()
        if self.lower[-1] <= 0.0:
            raise ConfigError(f"template {self.name!r}: the duration d needs a lower bound > 0")

    def torque(self, x: FloatArray, t: float, w: FloatArray, u_last: FloatArray) -> FloatArray:
        """Table 7.1's profile of every joint at ``t`` [s], shape (n_joints,) [Nm]."""
        n, d = self.n_joints, float(w[-1])
        if self.from_last_torque:
            offsets = [float(o) for o in w[:n]]
            heights = [height_from_last_torque(float(u_last[i]), offsets[i], self.start_reading)
                       for i in range(n)]
        else:
            heights = [self.sign * float(a) for a in w[0 : 2 * n : 2]]
            offsets = [float(o) for o in w[1 : 2 * n : 2]]
        profile = ascending_profile if self.shape == "ascending" else descending_profile
        return np.array([profile(t, a, o, d) for a, o in zip(heights, offsets, strict=True)])

    def duration(self, w: FloatArray) -> float:
        """The duration parameter ``d`` [s] (the last parameter)."""
        return float(w[-1])


@dataclass(frozen=True)
class PDBalancer(MotionTemplate):
    """The balancing template m5 of Table 7.1: ``u = -k1 w - k2 w'`` for ``hold`` seconds.

    ``w`` is the angle of the first joint from upright (wrapped to ``(-pi, pi]``) and ``w'``
    its velocity; the template ends the episode. With ``n_joints = n > 1`` the gains are two
    ``n x n`` matrices, ``u = -K1 wrap(q) - K2 qd`` (Sec. 7.5.1.2; m0 of Sec. 7.5.2).

    Parameters
    ----------
    name : str
        Template name.
    lower, upper : array_like, shape (2 n^2,)
        Box of ``(k1, k2)`` [Nm/rad], [Nm s/rad] (``K1`` then ``K2`` row-major for ``n > 1``).
    hold : float
        Duration [s] (20 s in Sec. 7.5.1.1).
    n_joints : int
        Controlled joints ``n`` (the first ``n`` of the state's angles and velocities).
    """

    name: str
    lower: FloatArray
    upper: FloatArray
    hold: float = 20.0
    n_joints: int = 1
    parameter_names: tuple[str, ...] = ("k1", "k2")
    ends_episode: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.hold) and self.hold > 0.0):
            raise ConfigError(f"hold must be a duration > 0 [s], got {self.hold}")
        object.__setattr__(self, "parameter_names", gain_names(self.name, self.n_joints))
        self._check_box()

    def torque(self, x: FloatArray, t: float, w: FloatArray, u_last: FloatArray) -> FloatArray:
        """``-K1 wrap(q) - K2 qd`` of the state ``x = [q, qd]``, shape (n_joints,) [Nm]."""
        s = check_array("state", x, (None,))
        n, n_q = self.n_joints, s.shape[0] // 2
        return regulator_profile(wrap_angle(s[:n]), s[n_q : n_q + n], w)

    def duration(self, w: FloatArray) -> float:
        """``hold`` [s]."""
        return float(self.hold)


@dataclass(frozen=True)
class SetPointRegulator(MotionTemplate):
    """``u = -K1 (q - q*) - K2 qd`` for a duration ``d``: m1 of the 2-link balancing (Sec. 7.5.2).

    Parameters ``(K1 (n^2), K2 (n^2), q*_1 .. q*_n, d)`` (11 for ``n = 2``): the gains
    row-major [Nm/rad], [Nm s/rad], the set-point per joint [rad] and the duration [s].

    Parameters
    ----------
    name : str
        Template name.
    lower, upper : array_like, shape (2 n^2 + n + 1,)
        The box (the duration's lower bound > 0).
    n_joints : int
        Controlled joints ``n``.
    """

    name: str
    lower: FloatArray
    upper: FloatArray
    n_joints: int = 2
    parameter_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = self.n_joints
        names = (*gain_names(self.name, n), *(f"q{i + 1}_set" for i in range(n)), "d")
        object.__setattr__(self, "parameter_names", names)
        self._check_box()
        if self.lower[-1] <= 0.0:
            raise ConfigError(f"template {self.name!r}: the duration d needs a lower bound > 0")

    def torque(self, x: FloatArray, t: float, w: FloatArray, u_last: FloatArray) -> FloatArray:
        """``-K1 (q - q*) - K2 qd``, shape (n_joints,) [Nm]."""
        s = check_array("state", x, (None,))
        n, n_q = self.n_joints, s.shape[0] // 2
        gains = 2 * n * n
        return regulator_profile(s[:n] - w[gains : gains + n], s[n_q : n_q + n], w[:gains])

    def duration(self, w: FloatArray) -> float:
        """The duration parameter ``d`` [s] (the last parameter)."""
        return float(w[-1])


def gain_names(name: str, n: int) -> tuple[str, ...]:
    """``("k1", "k2")`` for one joint, else ``K1_11 .. K1_nn, K2_11 .. K2_nn`` (row-major).

    Raises
    ------
    ConfigError
        For ``n < 1``.
    """
    if n < 1:
        raise ConfigError(f"template {name!r}: n_joints must be >= 1, got {n}")
    if n == 1:
        return ("k1", "k2")
    return tuple(f"K{m}_{i + 1}{j + 1}" for m in (1, 2) for i in range(n) for j in range(n))
