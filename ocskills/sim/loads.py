"""Loads carried by a robot in MuJoCo only: a weight the models of the controller do not know.

:func:`add_load` hangs a solid sphere of ``mass`` [kg] and radius ``radius`` [m] (inertia
``2/5 m r^2``, no contacts) at the origin of a body of the spec (e.g. a hand frame), thesis
Sec. 6.3.3's "heavy weight" in the hands as an internal perturbation.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ocskills.core.exceptions import ConfigError, UnknownNameError


def add_load(mjspec: mujoco.MjSpec, body: str, mass: float, radius: float = 0.02) -> None:
    """Attach a sphere of ``mass`` [kg], ``radius`` [m] at body ``body`` of ``mjspec``.

    Raises
    ------
    UnknownNameError
        If ``mjspec`` has no body ``body``.
    ConfigError
        If ``mass`` or ``radius`` is not a finite number > 0.
    """
    if not (np.isfinite(mass) and mass > 0 and np.isfinite(radius) and radius > 0):
        raise ConfigError(f"a load needs mass > 0 [kg] and radius > 0 [m], got {mass}, {radius}")
    parent = mjspec.body(body)
    if parent is None:
        raise UnknownNameError("body", body, [b.name for b in mjspec.bodies])
    load = parent.add_body()
    load.name = f"{body}_load"
    load.mass = float(mass)
    load.inertia = np.full(3, 0.4 * mass * radius ** 2)
    load.explicitinertial = True
    geom = load.add_geom()
    geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
    geom.size = np.array([radius, 0.0, 0.0])
    geom.contype = geom.conaffinity = 0
    geom.mass = geom.density = 0.0
    geom.rgba = np.array([0.8, 0.2, 0.2, 1.0])
