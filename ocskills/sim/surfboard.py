r"""The moving support platform ("surfboard", thesis Sec. 6.4.1) and forces on the torso.

:func:`add_platform` puts a mocap box under the robot whose top face is the floor (z = 0 at
rest; the floor plane is lowered out of the way); :func:`tilt_trajectory` draws the platform's
two tilt angles (about x and about y; the thesis' ``Theta_x`` and ``Theta_z``) as random step
trajectories (random amplitudes in ``[-amplitude, amplitude]``, random durations) smoothed by a
third-order low-pass filter with its three poles at ``pole`` (0.997 in the thesis, per
simulation step),

.. math:: H(z) = \left(\frac{1 - p}{1 - p z^{-1}}\right)^3 .

:class:`Surfboard` is the ``perturb(twin, t)`` hook of a simulation: it sets the platform's
orientation (rotation about the top centre, ``R = R_y(theta_y) R_x(theta_x)``) and applies the
wind forces [N] to a body at its centre of mass in the time windows given.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.sim.tree_twin import TreeTwin

#: Name of the platform's mocap body and geom.
PLATFORM = "platform"
#: Half extents of the platform box [m] and how far the floor plane is lowered [m].
PLATFORM_HALF = (0.3, 0.3, 0.02)
FLOOR_DROP = 0.5


def add_platform(mjspec: mujoco.MjSpec) -> None:
    """Add the mocap platform (top face at z = 0) and lower the floor plane by ``FLOOR_DROP``."""
    mjspec.geom("floor").pos = np.array([0.0, 0.0, -FLOOR_DROP])
    body = mjspec.worldbody.add_body()
    body.name = PLATFORM
    body.mocap = True
    geom = body.add_geom()
    geom.name = PLATFORM
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = np.array(PLATFORM_HALF)
    geom.pos = np.array([0.0, 0.0, -PLATFORM_HALF[2]])
    geom.contype = geom.conaffinity = 1
    geom.rgba = np.array([0.6, 0.5, 0.3, 1.0])


def tilt_trajectory(rng: np.random.Generator, steps: int, dt: float, amplitude: float,
                    durations: tuple[float, float], pole: float = 0.997) -> FloatArray:
    """Two filtered random step trajectories (steps, 2) [rad], one per tilt axis.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the amplitudes and durations.
    steps : int
        Number of samples (simulation steps).
    dt : float
        Sample time [s].
    amplitude : float
        Step amplitudes are uniform in ``[-amplitude, amplitude]`` [rad].
    durations : (float, float)
        Step durations are uniform in this range [s].
    pole : float
        The filter's triple pole, in [0, 1).

    Raises
    ------
    ConfigError
        For a bad amplitude, duration range or pole.
    """
    lo, hi = durations
    if not (amplitude >= 0 and 0 < lo <= hi and 0 <= pole < 1 and dt > 0):
        raise ConfigError(f"bad tilt trajectory: amplitude {amplitude} rad, durations "
                          f"{durations} s, pole {pole}, dt {dt} s")
    out = np.zeros((steps, 2))
    for axis in range(2):
        k = 0
        while k < steps:
            n = max(1, int(round(rng.uniform(lo, hi) / dt)))
            out[k:k + n, axis] = rng.uniform(-amplitude, amplitude)
            k += n
    from scipy.signal import lfilter  # lazily: scipy.signal costs seconds to import

    b, a = [1.0 - pole], [1.0, -pole]
    for _ in range(3):
        out = lfilter(b, a, out, axis=0)
    return np.asarray(out, dtype=float)


class Wind(NamedTuple):
    """A constant force on a body over a time window.

    Attributes
    ----------
    force : tuple of float
        World force [N], (3,).
    start, stop : float
        Time window [s] (``stop`` may be ``inf``).
    """

    force: tuple[float, float, float]
    start: float
    stop: float


def tilt_quaternion(angles: FloatArray) -> FloatArray:
    """Quaternion (w, x, y, z) of ``R_y(angles[1]) R_x(angles[0])``, angles (2,) [rad]."""
    qx = np.array([np.cos(angles[0] / 2), np.sin(angles[0] / 2), 0.0, 0.0])
    qy = np.array([np.cos(angles[1] / 2), 0.0, np.sin(angles[1] / 2), 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qy, qx)
    return out


class Surfboard:
    """The ``perturb(twin, t)`` hook: platform tilts sampled at the twin's step, and winds.

    Parameters
    ----------
    twin : TreeTwin
        A twin with :func:`add_platform`.
    tilts : array_like, shape (steps, 2)
        Tilt angles [rad] about x and y per simulation step (:func:`tilt_trajectory`); the last
        one is held after the end.
    winds : sequence of Wind
        Forces on ``body``.
    body : str
        The body the winds push (the torso).
    """

    def __init__(self, twin: TreeTwin, tilts: FloatArray, winds: Sequence[Wind] = (),
                 body: str = "torso") -> None:
        self.tilts = check_array("tilts", tilts, (None, 2))
        self.winds = tuple(winds)
        self.mocap = int(twin.model.body(PLATFORM).mocapid[0])
        self.body = int(twin.model.body(body).id)
        self.dt = float(twin.model.opt.timestep)

    def __call__(self, twin: TreeTwin, t: float) -> None:
        """Set the platform's orientation and the wind forces at time ``t`` [s]."""
        k = min(int(round(t / self.dt)), self.tilts.shape[0] - 1)
        twin.data.mocap_quat[self.mocap] = tilt_quaternion(self.tilts[k])
        force = np.zeros(3)
        for wind in self.winds:
            if wind.start <= t < wind.stop:
                force += np.asarray(wind.force, dtype=float)
        twin.data.xfrc_applied[self.body, :3] = force
