r"""Velocity profiles of the balancing motion templates (ch. 10 appendix, Fig. 10.7).

Per joint, with ``t`` the time since the template started [s], ``q_0`` and ``v_0`` the joint
position [rad] and velocity [rad/s] at its start:

**m1** drives the joint to the set-point ``p_1`` in an acceleration phase of ``d_1`` seconds and a
deceleration phase of ``d_2`` seconds,

.. math::
   v_D(t) &= -k_1\Big(1 - \frac{2}{1 + \exp(-6 c_1 t / d_1)}\Big) + v_0
           = v_0 + k_1 \tanh(3 c_1 t / d_1),                  && 0 \le t \le d_1 \\
   v_D(t) &= \tilde k_1\Big(1 - \frac{2}{1 + \exp(-6 c_2 (1 - \frac{t - d_1}{d_2}))}\Big)
           = -\tilde k_1 \tanh\big(3 c_2 (1 - \tfrac{t - d_1}{d_2})\big), && d_1 \le t \le d_1 + d_2

and ``v_D = 0`` afterwards. ``k_1`` and ``\tilde k_1`` make the velocity continuous at ``d_1``
and the integral over both phases equal to ``p_1 - q_0``: with ``T_i = \tanh(3 c_i)`` and
``A_i = d_i \ln\cosh(3 c_i) / (3 c_i)`` (the integrals of the two ``tanh`` shapes),

.. math::
   k_1 = \frac{p_1 - q_0 - v_0 (d_1 + A_2 / T_2)}{A_1 + T_1 A_2 / T_2}, \qquad
   \tilde k_1 = -(v_0 + k_1 T_1) / T_2 .

**m2** stabilizes the joint at its upright value ``q^*`` (0, or ``pi`` for ``phi_4``): the same
acceleration phase (its own ``c_1``, ``d_1``), then the decaying exponential
``v_D(t) = \tilde k_2 \exp(-c_2 (t - d_1))`` for all ``t >= d_1`` (``c_2`` a rate [1/s]), with

.. math::
   k_2 = \frac{q^* - q_0 - v_0 (d_1 + 1 / c_2)}{A_1 + T_1 / c_2}, \qquad
   \tilde k_2 = v_0 + k_2 T_1

(continuous velocity at ``d_1``, position converging to ``q^*``). The desired positions
``q_D(t) = q_0 + \int_0^t v_D`` are evaluated in closed form. All functions broadcast over
joints and batches: per-joint arrays of shape (..., n), durations of shape (...,) or (..., 1),
times of shape (..., 1) or broadcastable to (..., n).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.types import FloatArray

__all__ = [
    "M1Params",
    "M2Params",
    "ProfileConstants",
    "log_cosh",
    "m1_constants",
    "m1_desired",
    "m2_constants",
    "m2_desired",
]


class M1Params(NamedTuple):
    """Parameters of m1: per joint (..., n) ``p1`` [rad], ``c1``, ``c2``, gains; ``d1``, ``d2``.

    ``kp`` [Nm/rad] and ``kd`` [Nm s/rad] are the PD gains; ``d1``, ``d2`` (..., 1) [s] the
    durations of the acceleration and the deceleration phase (shared by the joints).
    """

    p1: FloatArray
    c1: FloatArray
    c2: FloatArray
    kp: FloatArray
    kd: FloatArray
    d1: FloatArray
    d2: FloatArray


class M2Params(NamedTuple):
    """Parameters of m2: per joint (..., n) ``c1``, the decay rate ``c2`` [1/s], gains; ``d1``.

    ``d1`` (..., 1) [s] is the duration of the acceleration phase (shared by the joints).
    """

    c1: FloatArray
    c2: FloatArray
    kp: FloatArray
    kd: FloatArray
    d1: FloatArray


class ProfileConstants(NamedTuple):
    """``k`` and ``k~`` of a template's profile (..., n) [rad/s]."""

    k: FloatArray
    k_tilde: FloatArray


def log_cosh(x: ArrayLike) -> FloatArray:
    """``ln cosh(x)`` without overflow."""
    a = np.abs(np.asarray(x, dtype=np.float64))
    return np.asarray(a + np.log1p(np.exp(-2.0 * a)) - np.log(2.0))


def _tanh_integral(c: FloatArray, d: FloatArray) -> FloatArray:
    """``A = int_0^d tanh(3 c t / d) dt = d ln cosh(3 c) / (3 c)``."""
    return np.asarray(d * log_cosh(3.0 * c) / (3.0 * c))


def m1_constants(
    p1: ArrayLike, q0: ArrayLike, v0: ArrayLike, c1: ArrayLike, c2: ArrayLike,
    d1: ArrayLike, d2: ArrayLike,
) -> ProfileConstants:
    """``k_1``, ``k~_1`` of m1 (module docstring): continuity at ``d_1``, end at ``p_1``."""
    c1a, c2a = np.asarray(c1, dtype=np.float64), np.asarray(c2, dtype=np.float64)
    d1a, d2a = np.asarray(d1, dtype=np.float64), np.asarray(d2, dtype=np.float64)
    t1, t2 = np.tanh(3.0 * c1a), np.tanh(3.0 * c2a)
    a1, a2 = _tanh_integral(c1a, d1a), _tanh_integral(c2a, d2a)
    v = np.asarray(v0, dtype=np.float64)
    k1 = (np.asarray(p1) - np.asarray(q0) - v * (d1a + a2 / t2)) / (a1 + t1 * a2 / t2)
    return ProfileConstants(np.asarray(k1), np.asarray(-(v + k1 * t1) / t2))


def m2_constants(
    target: ArrayLike, q0: ArrayLike, v0: ArrayLike, c1: ArrayLike, c2: ArrayLike,
    d1: ArrayLike,
) -> ProfileConstants:
    """``k_2``, ``k~_2`` of m2 (module docstring): continuity at ``d_1``, limit ``q^*``."""
    c1a, c2a = np.asarray(c1, dtype=np.float64), np.asarray(c2, dtype=np.float64)
    d1a = np.asarray(d1, dtype=np.float64)
    t1, a1 = np.tanh(3.0 * c1a), _tanh_integral(c1a, d1a)
    v = np.asarray(v0, dtype=np.float64)
    k2 = (np.asarray(target) - np.asarray(q0) - v * (d1a + 1.0 / c2a)) / (a1 + t1 / c2a)
    return ProfileConstants(np.asarray(k2), np.asarray(v + k2 * t1))


def _acceleration(
    t: FloatArray, q0: FloatArray, v0: FloatArray, k: FloatArray, c1: FloatArray, d1: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Position and velocity of the acceleration phase at ``t`` (clipped to ``[0, d_1]``)."""
    tc = np.clip(t, 0.0, d1)
    a = 3.0 * c1 / d1
    return q0 + v0 * tc + k * log_cosh(a * tc) / a, v0 + k * np.tanh(a * tc)


def m1_desired(
    t: ArrayLike, q0: ArrayLike, v0: ArrayLike, params: M1Params
) -> tuple[FloatArray, FloatArray]:
    """Desired position [rad] and velocity [rad/s] of m1 at times ``t`` [s] since its start.

    Parameters
    ----------
    t : array_like, shape (..., 1) or broadcastable to (..., n)
        Times since the template started [s].
    q0, v0 : array_like, shape (..., n)
        Joint positions [rad] and velocities [rad/s] at the start.
    params : M1Params
        The template's parameters.
    """
    p = params
    ta, q0a, v0a = (np.asarray(a, dtype=np.float64) for a in (t, q0, v0))
    k, kt = m1_constants(p.p1, q0a, v0a, p.c1, p.c2, p.d1, p.d2)
    q_acc, v_acc = _acceleration(ta, q0a, v0a, k, p.c1, p.d1)
    tau = np.clip(ta - p.d1, 0.0, p.d2)
    b = 3.0 * p.c2
    v_dec = -kt * np.tanh(b * (1.0 - tau / p.d2))
    q_dec = q_acc - kt * (p.d2 / b) * (log_cosh(b) - log_cosh(b * (1.0 - tau / p.d2)))
    accelerating = ta < p.d1
    v = np.where(accelerating, v_acc, np.where(ta < p.d1 + p.d2, v_dec, 0.0))
    return np.where(accelerating, q_acc, q_dec), v


def m2_desired(
    t: ArrayLike, q0: ArrayLike, v0: ArrayLike, target: ArrayLike, params: M2Params
) -> tuple[FloatArray, FloatArray]:
    """Desired position [rad] and velocity [rad/s] of m2 at times ``t`` [s] since its start.

    Parameters
    ----------
    t : array_like, shape (..., 1) or broadcastable to (..., n)
        Times since the template started [s].
    q0, v0 : array_like, shape (..., n)
        Joint positions [rad] and velocities [rad/s] at the start.
    target : array_like, shape (n,) or (..., n)
        Upright joint values ``q^*`` [rad].
    params : M2Params
        The template's parameters.
    """
    p = params
    ta, q0a, v0a = (np.asarray(a, dtype=np.float64) for a in (t, q0, v0))
    k, kt = m2_constants(target, q0a, v0a, p.c1, p.c2, p.d1)
    q_acc, v_acc = _acceleration(ta, q0a, v0a, k, p.c1, p.d1)
    tau = np.maximum(ta - p.d1, 0.0)
    decay = np.exp(-p.c2 * tau)
    accelerating = ta < p.d1
    q = np.where(accelerating, q_acc, q_acc + kt * (1.0 - decay) / p.c2)
    return q, np.where(accelerating, v_acc, kt * decay)
