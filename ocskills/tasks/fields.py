r"""CasADi vector fields ``x_dot = f(x, u)`` of the point-mass and kinematic tasks.

The point-mass tasks are written directly in CasADi (DESIGN.md); these are their continuous-time
models, discretized by :class:`~ocskills.symbolic.ode.OdeDynamics`:

- :func:`velocity_control` - the control sets the velocity, ``x_dot = u`` (static puddle world,
  kinematic 3-link arm);
- :func:`point_mass_field` - a ``dim``-D point mass pushed by a force,
  ``[p_dot, v_dot] = [v, F / m]`` (dynamic puddle world; the via-point task is the unit mass
  in 1-D, where ``F = u`` is the acceleration).
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca

VectorField = Callable[[ca.SX, ca.SX], ca.SX]


def velocity_control(x: ca.SX, u: ca.SX) -> ca.SX:
    """``x_dot = u``: the control is the velocity (of a point or of the joints)."""
    return u


def point_mass_field(dim: int, mass: float) -> VectorField:
    """Vector field ``[p_dot, v_dot] = [v, F / m]`` on ``x = [p, v]`` (2 dim,), ``u = F`` (dim,).

    Parameters
    ----------
    dim : int
        Number of position coordinates.
    mass : float
        Point mass [kg].
    """

    def f(x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[dim:], u / mass)

    return f
