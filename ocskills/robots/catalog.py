"""The robots of the thesis, each defined once as a :class:`PlanarChainSpec`, and the test trees.

Parameters the thesis gives are used verbatim; the others are documented choices (see
``models/README.md``). ``robot_spec(name)`` returns the spec; its URDF is ``models/{name}.urdf``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ocskills.core.registry import Registry
from ocskills.robots.biped import small_biped
from ocskills.robots.chain_spec import POINT_INERTIA, LinkSpec, PlanarChainSpec
from ocskills.robots.hoap2 import hoap2
from ocskills.robots.tree_spec import TreeSpec


def _rod(mass: float, length: float) -> float:
    """Inertia of a uniform rod about its center [kg m^2]."""
    return mass * length**2 / 12.0


def pendulum() -> PlanarChainSpec:
    """1-link pendulum of ch. 4.5.1: ``0.5 m l^2 th'' = m g sin(th) + u``, m = 1 kg, l = 1 m.

    No rigid body with its mass at or inside the link has inertia ``0.5 m l^2`` about the pivot
    *and* gravity torque ``m g l sin(th)``; a point mass of ``2 m`` at ``l / 2`` has both exactly
    (``2m (l/2)^2 = 0.5 m l^2``, ``2m g (l/2) = m g l``), so that is the model. ``th = 0`` is
    upright; |u| <= 5 Nm.
    """
    return PlanarChainSpec(
        name="pendulum",
        links=(LinkSpec("link", length=1.0, mass=2.0, com=0.5, inertia=POINT_INERTIA, effort=5.0),),
        base_height=1.5,
        description="1-link pendulum of ch. 4.5.1 (0.5 m l^2 th'' = m g sin th + u, m=1 kg, l=1 m)",
    )


def acrobot() -> PlanarChainSpec:
    """Acrobot of ch. 4.5.2: both masses 1 kg, both links 0.5 m, elbow torque |u| <= 5 Nm.

    Sutton & Barto's acrobot with the thesis' masses and lengths; the centers of mass sit at the
    link centers and the inertias are those of uniform rods (the thesis does not give them).
    """
    return PlanarChainSpec(
        name="acrobot",
        links=(
            LinkSpec("link1", length=0.5, mass=1.0, com=0.25, inertia=_rod(1.0, 0.5), effort=0.0,
                     joint="shoulder"),
            LinkSpec("link2", length=0.5, mass=1.0, com=0.25, inertia=_rod(1.0, 0.5), effort=5.0,
                     joint="elbow"),
        ),
        base_height=1.2,
        description="acrobot of ch. 4.5.2 (m1=m2=1 kg, l1=l2=0.5 m, elbow torque |u|<=5 Nm)",
    )


def double_pendulum() -> PlanarChainSpec:
    """2-link pendulum of ch. 7.5.1.2: links 1 m, 1 kg point masses at the link centers.

    The thesis gives no torque limits; we use |u| <= 10 Nm on both joints.
    """
    return PlanarChainSpec(
        name="double_pendulum",
        links=(
            LinkSpec("link1", 1.0, 1.0, 0.5, POINT_INERTIA, effort=10.0, joint="joint1"),
            LinkSpec("link2", 1.0, 1.0, 0.5, POINT_INERTIA, effort=10.0, joint="joint2"),
        ),
        base_height=2.5,
        description="2-link pendulum of ch. 7.5.1.2 (1 m, 1 kg at the link center, |u|<=10 Nm)",
    )


def balancer2() -> PlanarChainSpec:
    """2-link balancer of ch. 7.5.2 / 10.5.1: l = 1 m and m = 35 kg per link.

    Angles are measured as in ch. 7.5.2 (positive = tilting forward, ``axis = +1``): ankle
    [-0.8, 0.4] rad, hip [-0.1, 1.5] rad; |u_ankle| <= 70 Nm, |u_hip| <= 500 Nm. Uniform rods.
    """
    m, length = 35.0, 1.0
    return PlanarChainSpec(
        name="balancer2",
        links=(
            LinkSpec("legs", length, m, length / 2, _rod(m, length), lower=-0.8, upper=0.4,
                     effort=70.0, joint="ankle"),
            LinkSpec("torso", length, m, length / 2, _rod(m, length), lower=-0.1, upper=1.5,
                     effort=500.0, joint="hip"),
        ),
        axis=1,
        description="2-link balancer of ch. 7.5.2/10.5.1 (2 x 1 m, 2 x 35 kg)",
    )



#: Body height [m] and mass [kg] of the 4-link humanoid of ch. 8.3.2.
HUMANOID_HEIGHT = 2.0
HUMANOID_MASS = 70.0


def balancer4() -> PlanarChainSpec:
    """4-link humanoid of ch. 8.3.2 (70 kg, 2 m): ankle, knee, hip and shoulder (arm) joints.

    Segment lengths, masses, centers of mass and radii of gyration follow Winter (2009),
    *Biomechanics and Motor Control of Human Movement*, 4th ed., Tables 4.1 and Fig. 4.1, for
    H = 2 m and M = 70 kg; both legs and both arms are lumped into one link each, and the
    massless feet form the fixed base. Joint ranges (Table 8.6) and torque limits (ankle 70, knee
    500, hip 500, arm 250 Nm) are the thesis'. Hip flexion and knee extension are negative angles
    (default axis), the arm hangs down at 0 and a positive angle raises it forwards.
    """
    h, m = HUMANOID_HEIGHT, HUMANOID_MASS
    shank_l, thigh_l, trunk_l, arm_l = 0.246 * h, 0.245 * h, 0.288 * h, 0.332 * h
    shank_m, thigh_m, trunk_m, arm_m = 2 * 0.0465 * m, 2 * 0.100 * m, 0.578 * m, 2 * 0.050 * m
    return PlanarChainSpec(
        name="balancer4",
        links=(
            LinkSpec("shank", shank_l, shank_m, 0.567 * shank_l, shank_m * (0.302 * shank_l) ** 2,
                     lower=-0.8, upper=0.8, effort=70.0, joint="ankle"),
            LinkSpec("thigh", thigh_l, thigh_m, 0.567 * thigh_l, thigh_m * (0.323 * thigh_l) ** 2,
                     lower=-0.05, upper=2.5, effort=500.0, joint="knee"),
            LinkSpec("trunk", trunk_l, trunk_m, 0.660 * trunk_l, trunk_m * (0.503 * trunk_l) ** 2,
                     lower=-2.0, upper=0.1, effort=500.0, joint="hip"),
            LinkSpec("arm", arm_l, arm_m, 0.530 * arm_l, arm_m * (0.368 * arm_l) ** 2,
                     direction=-1, lower=-0.6, upper=3.0, effort=250.0, joint="shoulder"),
        ),
        base_height=0.039 * h,
        description="4-link humanoid of ch. 8.3.2 (70 kg, 2 m; Winter 2009 anthropometrics)",
    )


def arm3() -> PlanarChainSpec:
    """Planar 3-link arm of ch. 3.5.2 (links of different weights on a fixed base).

    The thesis gives no parameters: links of 0.5 m with 3, 2 and 1 kg (uniform rods), joint
    ranges of +-2.8 rad, 50 Nm motors (used only when the arm is driven by torques).
    """
    lim = 2.8
    return PlanarChainSpec(
        name="arm3",
        links=(
            LinkSpec("link1", 0.5, 3.0, 0.25, _rod(3.0, 0.5), lower=-lim, upper=lim, effort=50.0,
                     joint="joint1"),
            LinkSpec("link2", 0.5, 2.0, 0.25, _rod(2.0, 0.5), lower=-lim, upper=lim, effort=50.0,
                     joint="joint2"),
            LinkSpec("link3", 0.5, 1.0, 0.25, _rod(1.0, 0.5), lower=-lim, upper=lim, effort=50.0,
                     joint="joint3"),
        ),
        description="planar 3-link arm of ch. 3.5.2 (0.5 m links, 3/2/1 kg)",
    )


#: The planar robots of the thesis, in the order of its chapters.
ROBOTS: Registry[Callable[[], PlanarChainSpec]] = Registry("robot", sort=False)
for _factory in (pendulum, acrobot, double_pendulum, balancer2, balancer4, arm3):
    ROBOTS.add(_factory.__name__, _factory)


def random_parameters(spec: PlanarChainSpec, rng: np.random.Generator) -> PlanarChainSpec:
    """A variant of ``spec`` with random link lengths in [0.3, 1.5] m and masses in [0.5, 50] kg.

    Lengths are drawn first, then masses (``rng.uniform``); used by the cross-checks.
    """
    n = spec.n_joints
    return spec.with_parameters(
        lengths=rng.uniform(0.3, 1.5, size=n), masses=rng.uniform(0.5, 50.0, size=n)
    )


def robot_names() -> tuple[str, ...]:
    """Names of the built-in robots."""
    return ROBOTS.names()


def robot_spec(name: str) -> PlanarChainSpec:
    """The spec of a built-in robot.

    Raises
    ------
    UnknownNameError
        If ``name`` is not one of :func:`robot_names`.
    """
    return ROBOTS.get(name)()


#: Kinematic trees (:class:`~ocskills.robots.tree_spec.TreeSpec`): the test biped and the
#: HOAP-2-like humanoid of ch. 6.
TREE_ROBOTS: Registry[Callable[[], TreeSpec]] = Registry("tree robot", sort=False)
TREE_ROBOTS.add("small_biped", small_biped)
TREE_ROBOTS.add("hoap2", hoap2)


def tree_robot_names() -> tuple[str, ...]:
    """Names of the built-in kinematic trees."""
    return TREE_ROBOTS.names()


def tree_robot_spec(name: str) -> TreeSpec:
    """The spec of a built-in kinematic tree.

    Raises
    ------
    UnknownNameError
        If ``name`` is not one of :func:`tree_robot_names`.
    """
    return TREE_ROBOTS.get(name)()
