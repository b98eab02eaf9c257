r"""Joints moved outside the synergies along keyframe trajectories (thesis Sec. 6.3.3, 6.4.2).

An internal perturbation of the balance loop: joints not under the synergies (the kick motion's
waist and free-leg hip joints) follow trajectories through keyframes ``(t_k, v_k)`` with the
smooth blend

.. math:: v(t) = v_k + (v_{k+1} - v_k) \, \sigma\!\left(\frac{t - t_k}{t_{k+1} - t_k}\right),
          \qquad \sigma(u) = 3u^2 - 2u^3,

zero velocity at every keyframe, held before the first and after the last one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array


def keyframe_trajectory(times: ArrayLike, values: ArrayLike, t: ArrayLike) -> FloatArray:
    """Values (..., j) at times ``t`` (...) [s] of keyframes ``times`` (k,) and ``values`` (k, j).

    Raises
    ------
    ShapeError
        If ``values`` has not one row per keyframe.
    ConfigError
        If the keyframe times are not strictly increasing.
    """
    tk = check_array("times", times, (None,))
    vk = check_array("values", values, (tk.size, None))
    if tk.size < 1 or np.any(np.diff(tk) <= 0):
        raise ConfigError(f"keyframe times must be strictly increasing, got {tk.tolist()}")
    tv = np.asarray(t, dtype=float)
    if tk.size == 1:
        return np.broadcast_to(vk[0], (*tv.shape, vk.shape[1])).copy()
    hi = np.clip(np.searchsorted(tk, tv, side="right"), 1, tk.size - 1)
    lo = hi - 1
    u = np.clip((tv - tk[lo]) / (tk[hi] - tk[lo]), 0.0, 1.0)
    w = (3.0 - 2.0 * u) * u * u
    return np.asarray(vk[lo] + (vk[hi] - vk[lo]) * w[..., None], dtype=float)


class JointMotion:
    """Overrides of some joint targets along keyframe trajectories.

    Parameters
    ----------
    joint_names : sequence of str
        All joints of the robot, in the order of the target vectors.
    fixed : mapping of str to float
        Joints held at constant angles [rad] (e.g. the lifted leg's posture).
    times : sequence of float
        Keyframe times [s], strictly increasing.
    keyframes : mapping of str to sequence of float
        Per moved joint its keyframe angles [rad], one per time; a joint also in ``fixed``
        moves by these values added to its fixed angle.
    """

    def __init__(self, joint_names: Sequence[str], fixed: Mapping[str, float],
                 times: Sequence[float], keyframes: Mapping[str, Sequence[float]]) -> None:
        names = list(joint_names)
        for name in (*fixed, *keyframes):
            if name not in names:
                raise UnknownNameError("joint", name, names)
        self._fixed_idx = np.array([names.index(n) for n in fixed], dtype=int)
        self._fixed = np.array([float(v) for v in fixed.values()])
        self._moved_idx = np.array([names.index(n) for n in keyframes], dtype=int)
        self._base = np.array([float(fixed.get(n, 0.0)) for n in keyframes])
        self._added = np.array([n in fixed for n in keyframes], dtype=bool)
        self.times = check_array("times", times, (None,))
        rows = [check_array(f"keyframes[{n!r}]", v, (self.times.size,))
                for n, v in keyframes.items()]
        self.values = np.array(rows, dtype=float).reshape(len(rows), self.times.size).T
        keyframe_trajectory(self.times, self.values, 0.0)  # validates the times

    def angles(self, t: ArrayLike) -> FloatArray:
        """Angles (..., m) [rad] of the moved joints at times ``t`` (...) [s]."""
        values = keyframe_trajectory(self.times, self.values, t)
        return np.asarray(np.where(self._added, self._base + values, values), dtype=float)

    def __call__(self, t: float, targets: FloatArray) -> FloatArray:
        """``targets`` (n,) [rad] with the fixed and moved joints overridden at time ``t`` [s]."""
        out = np.array(targets, dtype=float)
        out[self._fixed_idx] = self._fixed
        if self._moved_idx.size:
            out[self._moved_idx] = self.angles(t)
        return out
