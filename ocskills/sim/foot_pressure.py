r"""Foot pressure -> centre of pressure: the CoP from the touch sensors of a tree's soles.

The centre of pressure of normal forces ``f_i >= 0`` [N] acting at points ``p_i`` on a level
floor is their force-weighted mean position,

.. math:: p_{CoP} = \frac{\sum_i f_i \, (p_{i,x}, p_{i,y})}{\sum_i f_i},

the point of the floor about which the contact forces have no horizontal moment (thesis
Sec. 6.3.2: the measured CoP that the balance controller feeds back). With the touch sensors at
the sole corners of :mod:`ocskills.robots.biped` and box soles flat on the floor, MuJoCo's
box-plane contacts sit at the same corners, so this is the CoP of the contact forces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ShapeError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.sim.tree_twin import TreeTwin


class FootPressure(NamedTuple):
    """Touch-sensor readings with the sensor positions.

    Attributes
    ----------
    names : tuple of str
        Sensor names, in the order of the spec's sensors.
    points : ndarray, shape (k, 3)
        Sensor site positions in the world [m].
    forces : ndarray, shape (k,)
        Normal forces [N], >= 0.
    """

    names: tuple[str, ...]
    points: FloatArray
    forces: FloatArray


def center_of_pressure(points: ArrayLike, forces: ArrayLike) -> FloatArray:
    """Centre of pressure (2,) [m]: the force-weighted mean ``(x, y)`` of the points.

    Parameters
    ----------
    points : array_like, shape (k, 2) or (k, 3)
        Positions of the normal forces [m] (z, if given, is ignored).
    forces : array_like, shape (k,)
        Normal forces [N], >= 0.

    Raises
    ------
    ShapeError
        If the shapes do not match.
    BoundsError
        If a force is negative or all are zero (no contact: the CoP is undefined).
    """
    p = check_array("points", points, ndim=2)
    if p.shape[1] not in (2, 3):
        raise ShapeError("points (k, 2) or (k, 3)", (p.shape[0], 3), p.shape)
    f = check_array("forces", forces, (p.shape[0],))
    if np.any(f < 0.0):
        raise BoundsError(f"normal forces must be >= 0 [N], got {f.tolist()}")
    total = float(np.sum(f))
    if total <= 0.0:
        raise BoundsError("no contact force (all forces are 0): the centre of pressure is "
                          "undefined")
    return np.asarray(f @ p[:, :2] / total, dtype=float)


def foot_pressure(twin: TreeTwin) -> FootPressure:
    """Readings and world positions of all ``touch`` sensors of ``twin.spec`` (current state)."""
    names = tuple(s.name for s in twin.spec.sensors if s.kind == "touch")
    points = np.array([twin.data.site(n).xpos for n in names], dtype=float).reshape(-1, 3)
    forces = np.array([float(twin.data.sensor(n).data[0]) for n in names], dtype=float)
    return FootPressure(names, points, forces)


def measured_cop(twin: TreeTwin) -> FloatArray:
    """Centre of pressure (2,) [m] of the touch sensors at the twin's current state.

    Raises
    ------
    BoundsError
        If no touch sensor carries a force (the robot is off the floor).
    """
    pressure = foot_pressure(twin)
    return center_of_pressure(pressure.points, pressure.forces)
