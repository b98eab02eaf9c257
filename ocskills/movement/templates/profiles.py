r"""Torque profiles of the swing-up motion templates (Table 7.1), as pure functions.

With ``t`` the time since the template started [s], ``a`` the peak height [Nm], ``o`` the
offset and ``d`` the duration [s]:

.. math::
   u_{desc}(t) &= a\Big(1 - \frac{2}{1 + \exp(o - \frac{o}{d} t)}\Big)
                = a \tanh\Big(\frac{o}{2}\big(1 - \frac{t}{d}\big)\Big)
                && (m_0, m_2, m_4) \\
   u_{asc}(t) &= a\Big(\frac{2}{1 + \exp(-\frac{6 o}{d} t)} - 1\Big)
               = a \tanh\Big(\frac{3 o}{d} t\Big) && (m_1, m_3) \\
   u_{PD} &= -k_1 w - k_2 \dot w && (m_5) \\
   u_{reg} &= -K_1 (q - q^*) - K_2 \dot q && (\text{2-link } m_5, \text{ Sec. 7.5.2})

(the tanh forms are the same functions, evaluated without overflow). A descending profile
falls from ``a tanh(o / 2)`` at ``t = 0`` to 0 at ``t = d``; an ascending one rises from 0.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray

#: Readings of "m2 and m4 start with the last torque u_t" (README, "Motion templates (ch. 7)").
START_READINGS = ("start", "height")


def descending_profile(t: float, a: float, o: float, d: float) -> float:
    """``a (1 - 2 / (1 + exp(o - o t / d)))`` of Table 7.1 (m0, m2, m4) [Nm]."""
    return float(a * np.tanh(0.5 * o * (1.0 - t / d)))


def ascending_profile(t: float, a: float, o: float, d: float) -> float:
    """``a (2 / (1 + exp(-6 o t / d)) - 1)`` of Table 7.1 (m1, m3) [Nm]."""
    return float(a * np.tanh(3.0 * o * t / d))


def pd_profile(angle: float, velocity: float, k1: float, k2: float) -> float:
    """``-k1 w - k2 w'`` of Table 7.1 (m5): ``w`` the angle from upright [rad], ``w'`` [rad/s]."""
    return float(-k1 * angle - k2 * velocity)


def regulator_profile(error: FloatArray, velocity: FloatArray, gains: FloatArray) -> FloatArray:
    """``-K1 e - K2 qd`` (n,) [Nm] of the linear regulators of Sec. 7.5.1.2 / 7.5.2.

    Parameters
    ----------
    error : ndarray, shape (n,)
        Angle error ``e = q - q*`` [rad] (wrapped by the caller where angles wrap).
    velocity : ndarray, shape (n,)
        ``qd`` [rad/s].
    gains : ndarray, shape (2 n^2,)
        ``K1`` then ``K2``, each row-major (n, n) [Nm/rad], [Nm s/rad].
    """
    n = error.shape[0]
    k1 = gains[: n * n].reshape(n, n)
    k2 = gains[n * n : 2 * n * n].reshape(n, n)
    return np.asarray(-k1 @ error - k2 @ velocity)


def height_from_last_torque(u_last: float, o: float, reading: str = "start") -> float:
    """The height ``a_2`` of m2/m4 given by the last torque ``u_t`` (Sec. 7.5.1.1) [Nm].

    ``"start"``: the profile starts at ``u_t``, ``a_2 tanh(o_2 / 2) = u_t``;
    ``"height"``: ``a_2 = u_t``.

    Raises
    ------
    ConfigError
        For an unknown reading, or ``o = 0`` under ``"start"`` (no profile starts at ``u_t``).
    """
    if reading == "height":
        return float(u_last)
    if reading != "start":
        raise ConfigError(
            f"unknown start reading {reading!r}; valid readings: {', '.join(START_READINGS)}"
        )
    s = float(np.tanh(0.5 * o))
    if s == 0.0:
        raise ConfigError("offset o = 0: a descending profile cannot start at the last torque")
    return float(u_last) / s
