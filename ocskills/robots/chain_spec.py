"""Parameter sets of planar serial robots and the URDF generated from them.

A :class:`PlanarChainSpec` is the one source of truth of a robot: its URDF (under ``models/``)
is generated from it, and the CasADi, Pinocchio and MuJoCo models are all loaded from that URDF.

Conventions (see ``models/README.md``): the robot moves in the sagittal x-z plane, faces +x, and
gravity acts along -z. By default every joint is a revolute joint about the -y axis, so a positive
angle tilts a link that points up (+z) backwards (towards -x) and swings a link that points down
(-z) forwards (``PlanarChainSpec.axis`` flips this). ``q = 0`` is the configuration where every
link points along its ``direction``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ModelError
from ocskills.core.shapes import check_array
from ocskills.robots.tree_elements import BodySpec, FrameSpec, InertialSpec, JointSpec
from ocskills.robots.tree_spec import TreeSpec
from ocskills.robots.urdf_writer import tree_to_urdf

#: Rotational inertia [kg m^2] given to point masses: MuJoCo rejects exactly zero inertia.
POINT_INERTIA = 1e-9


@dataclass(frozen=True)
class LinkSpec:
    """One link of a planar chain and the joint that connects it to its parent.

    Attributes
    ----------
    name : str
        Link name; the joint is called ``{name}_joint`` unless ``joint`` is given.
    length : float
        Distance from this link's joint to the next joint / the tip frame [m].
    mass : float
        Link mass [kg].
    com : float
        Distance of the center of mass from the joint along ``direction`` [m].
    inertia : float
        Rotational inertia about the center of mass, around the joint axis [kg m^2].
    direction : int
        +1 if the link points up (+z) at ``q = 0``, -1 if it points down (-z).
    lower, upper : float or None
        Joint range [rad]; ``None`` for both gives a continuous joint.
    effort : float
        Torque limit [Nm]; 0 for an unactuated joint.
    joint : str, optional
        Joint name.
    """

    name: str
    length: float
    mass: float
    com: float
    inertia: float
    direction: int = 1
    lower: float | None = None
    upper: float | None = None
    effort: float = 0.0
    joint: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"a link name must be a non-empty string, got {self.name!r}")
        for attr in ("length", "mass", "com", "inertia", "effort"):
            val = getattr(self, attr)
            if isinstance(val, bool) or not isinstance(val, int | float | np.floating):
                raise ModelError(
                    f"link {self.name!r}: {attr} must be a number, got {type(val).__name__} "
                    f"{val!r}"
                )
            if not math.isfinite(val) or val < 0:
                raise ModelError(f"link {self.name!r}: {attr} must be finite and >= 0, got {val}")
        if self.mass <= 0 or self.inertia <= 0:
            raise ModelError(
                f"link {self.name!r}: mass and inertia must be > 0 "
                f"(use POINT_INERTIA={POINT_INERTIA} for a point mass)"
            )
        if self.direction not in (1, -1):
            raise ModelError(f"link {self.name!r}: direction must be +1 or -1")
        if (self.lower is None) != (self.upper is None):
            raise ModelError(f"link {self.name!r}: give both joint limits or neither")
        for bound in (self.lower, self.upper):
            if bound is not None and (isinstance(bound, bool) or not isinstance(
                    bound, int | float | np.floating) or not math.isfinite(bound)):
                raise ModelError(f"link {self.name!r}: joint limits must be finite numbers "
                                 f"[rad], got {bound!r}")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise ModelError(
                f"link {self.name!r}: lower joint limit {self.lower} > upper {self.upper}"
            )

    @property
    def joint_name(self) -> str:
        """Name of the joint that drives this link."""
        return self.joint or f"{self.name}_joint"

    @property
    def actuated(self) -> bool:
        """Whether the joint has a motor."""
        return self.effort > 0.0


@dataclass(frozen=True)
class PlanarChainSpec:
    """A planar serial chain on a fixed (massless) base.

    Attributes
    ----------
    name : str
        Robot name, also the URDF file stem.
    links : tuple of LinkSpec
        Links from the base outwards.
    base_height : float
        Height of the first joint above the floor [m].
    axis : int
        Sign of the y component of every joint axis: -1 (default) makes a positive angle tilt an
        upward link backwards; +1 makes it tilt forwards (used where the thesis measures
        angles that way, e.g. the 2-link balancer of ch. 7.5.2).
    gravity : float
        Gravitational acceleration [m/s^2], acting along -z.
    description : str
        One line on the robot and its source.
    """

    name: str
    links: tuple[LinkSpec, ...]
    base_height: float = 0.0
    gravity: float = 9.81
    description: str = ""
    axis: int = -1

    def __post_init__(self) -> None:
        if not self.links:
            raise ModelError(f"robot {self.name!r} has no links")
        if not all(isinstance(link, LinkSpec) for link in self.links):
            raise ModelError(f"robot {self.name!r}: links must be LinkSpec instances")
        if self.axis not in (1, -1):
            raise ModelError(f"robot {self.name!r}: axis must be +1 or -1")

    # -- derived quantities -------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of joints (= links)."""
        return len(self.links)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names from the base outwards."""
        return tuple(link.joint_name for link in self.links)

    @property
    def actuated_joints(self) -> tuple[int, ...]:
        """Indices of the joints with a motor."""
        return tuple(i for i, link in enumerate(self.links) if link.actuated)

    @property
    def torque_limits(self) -> np.ndarray:
        """Torque limits of the actuated joints [Nm], shape (n_u,)."""
        return np.array([self.links[i].effort for i in self.actuated_joints])

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint limits [rad] (-inf/+inf for continuous joints)."""
        lo = np.array([-np.inf if k.lower is None else k.lower for k in self.links])
        hi = np.array([np.inf if k.upper is None else k.upper for k in self.links])
        return lo, hi

    @property
    def actuation_matrix(self) -> np.ndarray:
        """Selection matrix ``S`` (n_joints, n_u): joint torques ``tau = S u``."""
        act = self.actuated_joints
        s = np.zeros((self.n_joints, len(act)))
        for col, i in enumerate(act):
            s[i, col] = 1.0
        return s

    @property
    def total_mass(self) -> float:
        """Mass of the moving links [kg]."""
        return float(sum(link.mass for link in self.links))

    def tip_frame(self, index: int) -> str:
        """Name of the frame at the far end of link ``index``."""
        return f"{self.links[index].name}_tip"

    def with_parameters(
        self, lengths: ArrayLike | None = None, masses: ArrayLike | None = None
    ) -> PlanarChainSpec:
        """A copy with new link lengths and masses, one per link (shape (n_joints,)).

        Centers of mass and inertias scale with the link: ``com/length`` is kept and the radius
        of gyration ``sqrt(inertia/mass)/length`` is kept (point masses stay point masses).
        """
        n = self.n_joints
        new_lengths = None if lengths is None else check_array("lengths", lengths, (n,))
        new_masses = None if masses is None else check_array("masses", masses, (n,))
        links = []
        for i, link in enumerate(self.links):
            length = link.length if new_lengths is None else float(new_lengths[i])
            mass = link.mass if new_masses is None else float(new_masses[i])
            scale = length / link.length if link.length > 0 else 1.0
            if link.inertia <= POINT_INERTIA:
                inertia = POINT_INERTIA
            else:
                inertia = link.inertia * (mass / link.mass) * scale**2
            links.append(replace(link, length=length, mass=mass, com=link.com * scale,
                                 inertia=inertia))
        return replace(self, links=tuple(links))

    # -- tree and URDF ------------------------------------------------------------------
    def to_tree(self) -> TreeSpec:
        """The chain as a fixed-base :class:`~ocskills.robots.tree_spec.TreeSpec`.

        Root ``base`` (massless), link ``i`` on joint ``i`` about ``(0, axis, 0)`` at
        ``(0, 0, base_height)`` for the first link and ``(0, 0, direction * length)`` of the
        previous link otherwise, center of mass at ``(0, 0, direction * com)``, inertia
        ``diag(I, I, min(I, POINT_INERTIA))``, and a frame ``{link}_tip`` at
        ``(0, 0, direction * length)``. Structural zeros are ``int`` so that the URDF text
        keeps them as ``0``.
        """
        bodies = [BodySpec("base")]
        frames = []
        parent, offset = "base", float(self.base_height)
        for link in self.links:
            d = link.direction
            inertia = float(link.inertia)
            izz = float(min(POINT_INERTIA, link.inertia))
            limits = (None, None) if link.lower is None else (
                float(link.lower), float(link.upper or 0.0)
            )
            joint = JointSpec(link.joint_name, axis=(0, self.axis, 0), xyz=(0, 0, offset),
                              rpy=(0, 0, 0), lower=limits[0], upper=limits[1],
                              effort=float(link.effort), velocity=1000.0)
            inertial = InertialSpec(float(link.mass), (0, 0, float(d * link.com)),
                                    (inertia, 0, 0, inertia, 0, izz))
            bodies.append(BodySpec(link.name, parent, joint, inertial))
            frames.append(FrameSpec(f"{link.name}_tip", link.name, (0, 0, float(d * link.length)),
                                    (0, 0, 0)))
            parent, offset = link.name, float(d * link.length)
        return TreeSpec(self.name, tuple(bodies), tuple(frames), gravity=self.gravity,
                        description=self.description)

    def to_urdf(self) -> str:
        """The URDF text of this robot (the file stored under ``models/``)."""
        return chain_to_urdf(self)


def chain_to_urdf(spec: PlanarChainSpec) -> str:
    """Generate the URDF of a planar chain: the URDF of :meth:`PlanarChainSpec.to_tree`.

    Each link gets an ``<inertial>`` only (no geometry: the MuJoCo twin adds visuals in code);
    a massless ``{link}_tip`` frame sits at the far end of every link, attached by a fixed joint.
    The rotational inertia about the axis ``I`` fills ``ixx = iyy = I``; ``izz`` is tiny, which
    keeps the inertia physically valid (triangle inequality) for MuJoCo.
    """
    return tree_to_urdf(spec.to_tree(), generator="ocskills.robots.chain_spec",
                        regenerate="ocskills.robots.model_files.write_models()")
