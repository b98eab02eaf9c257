r"""Look-up tables of the kinematic synergies: construction (Fig. 6.4) and interpolation.

A table of the synergy ``Phi_d`` (direction ``d``: 0 = x forward, 1 = y sideways) maps the
parameter ``s_d`` on the grid ``s_k = -1 + 2k/K`` (``K`` intervals, ``K = 80``: steps of 0.025) to
joint offsets ``dq_k = phi(q_k^KS) - q_init`` (thesis Sec. 6.3.1). :func:`build_table` walks from
``s = 0`` to ``+1`` and from ``0`` to ``-1``; at each entry it alternates step 1 and step 2 of a
:class:`~ocskills.movement.synergies.kinematic.two_step.TwoStepIK` backend until the pCoM is at
``c + h_d s_k e_d`` (the other coordinate at the centre) and the right sole back in place,
starting from the previous entry's configuration. A direction stops at the first entry the
backend cannot reach (joint limits); the table then covers ``[s_lo, s_hi]`` inside [-1, 1].
Between entries the offsets are interpolated linearly; beyond the reached range they saturate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.shapes import FloatArray
from ocskills.movement.synergies.kinematic.polygon import check_synergy_parameters
from ocskills.movement.synergies.kinematic.setup import SynergySetup
from ocskills.movement.synergies.kinematic.two_step import Poses, Residuals, TwoStepIK, residuals

#: Names of the two synergy directions (ours; the thesis calls the sideways one z).
AXES = ("x", "y")


@dataclass(frozen=True, eq=False)
class SynergyTable:
    """One kinematic synergy as a look-up table ``<s, dq>``.

    Attributes
    ----------
    axis : int
        0 for ``Phi_x`` (forward), 1 for ``Phi_y`` (sideways; the thesis' ``Phi_z``).
    s : ndarray, shape (k,)
        Ascending parameter values of the entries, a contiguous part of the grid with 0.
    offsets : ndarray, shape (k, n)
        Joint offsets from ``q_init`` [rad], ``spec.joint_names`` order.
    pcom : ndarray, shape (k, 2)
        pCoM reached at each entry, relative to the polygon's centre [m].
    residuals : ndarray, shape (k, 3)
        pCoM [m], right-foot (log6 norm; in single support the support sole's drift) and
        torso-tilt [rad] residuals of each entry.
    iterations : ndarray, shape (k,)
        Step-1/step-2 pairs spent on each entry.
    """

    axis: int
    s: FloatArray
    offsets: FloatArray
    pcom: FloatArray
    residuals: FloatArray
    iterations: FloatArray

    @property
    def s_range(self) -> tuple[float, float]:
        """The reached parameter range ``(s_lo, s_hi)``."""
        return float(self.s[0]), float(self.s[-1])

    def lookup(self, s: ArrayLike) -> FloatArray:
        """Joint offsets (..., n) [rad] at ``s`` (...) by linear interpolation, eq. (6.4) table.

        Values in [-1, 1] outside :attr:`s_range` give the end entry (saturation).

        Raises
        ------
        BoundsError
            If a value lies outside [-1, 1].
        """
        sv = check_synergy_parameters(s)
        flat = np.clip(sv.reshape(-1), self.s[0], self.s[-1])
        hi = np.clip(np.searchsorted(self.s, flat, side="right"), 1, len(self.s) - 1)
        lo = hi - 1
        span = self.s[hi] - self.s[lo]
        w = np.where(span > 0, (flat - self.s[lo]) / np.where(span > 0, span, 1.0), 0.0)
        out = self.offsets[lo] * (1.0 - w)[:, None] + self.offsets[hi] * w[:, None]
        return np.asarray(out.reshape(*sv.shape, self.offsets.shape[1]), dtype=float)


def parameter_grid(intervals: int) -> FloatArray:
    """The table grid ``-1 + 2k/K``, k = 0..K (``K`` even so that 0 is an entry).

    Raises
    ------
    ConfigError
        If ``intervals`` is not an even integer >= 2.
    """
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 2 \
            or intervals % 2:
        raise ConfigError(f"table intervals must be an even integer >= 2, got {intervals!r}")
    return np.linspace(-1.0, 1.0, intervals + 1)


def _residuals(setup: SynergySetup, poses: Poses, target: FloatArray) -> Residuals:
    """The residuals; in single support the foot residual is the left (support) sole's drift."""
    res = residuals(poses, target, setup.right_in_left, setup.upright_rotation)
    if setup.double_support:
        return res
    drift = pin.log6(pin.SE3(np.linalg.inv(setup.left_pose) @ poses.left)).vector
    return res._replace(foot=float(np.linalg.norm(drift)))


def _reach(setup: SynergySetup, backend: TwoStepIK, target: FloatArray, tol: float,
           foot_tol: float, max_iter: int) -> tuple[Poses, Residuals, int] | None:
    """Alternate step 1 and step 2 until ``target`` is reached; ``None`` if it is not.

    In single support (``setup.double_support`` false) there is no step 2; the foot residual is
    then the support sole's drift from its rest pose.
    """
    for it in range(1, max_iter + 1):
        backend.step_pcom(target)
        if setup.double_support:
            backend.step_foot()
        poses = backend.poses()
        if not np.all(np.isfinite(poses.q)):
            return None
        res = _residuals(setup, poses, target)
        if res.pcom < tol and res.foot < foot_tol:
            return poses, res, it
    return None


def build_table(
    setup: SynergySetup,
    backend: TwoStepIK,
    axis: int,
    intervals: int = 80,
    *,
    tol: float = 1e-6,
    foot_tol: float = 1e-6,
    max_iter: int = 50,
) -> SynergyTable:
    """Construct the table of ``Phi_axis`` by the alternating steps of Fig. 6.4.

    Parameters
    ----------
    setup : SynergySetup
        The robot in its initial posture.
    backend : TwoStepIK
        :class:`~ocskills.movement.synergies.kinematic.placo_ik.PlacoTwoStep` or
        :class:`~ocskills.movement.synergies.kinematic.jpi_ik.JpiTwoStep`.
    axis : {0, 1}
        Direction: 0 forward (x), 1 sideways (y).
    intervals : int
        ``K``, the number of grid intervals over [-1, 1] (even).
    tol : float
        pCoM tolerance of an entry [m].
    foot_tol : float
        Right-foot tolerance of an entry (norm of the relative pose's log6).
    max_iter : int
        Largest number of step-1/step-2 pairs per entry; an entry not reached in as many ends
        its direction.

    Raises
    ------
    ConfigError
        Bad ``axis``, ``intervals`` or tolerances.
    SolverError
        If not even the first entry next to ``s = 0`` is reached in either direction.
    """
    if axis not in (0, 1):
        raise ConfigError(f"axis must be 0 (x) or 1 (y), got {axis!r}")
    if not (tol > 0 and foot_tol > 0 and max_iter >= 1):
        raise ConfigError(f"tolerances must be > 0 and max_iter >= 1, got {tol}, {foot_tol}, "
                          f"{max_iter}")
    grid = parameter_grid(intervals)
    mid = intervals // 2
    unit = np.zeros(2)
    unit[axis] = 1.0
    entries: dict[int, tuple[FloatArray, FloatArray, FloatArray, int]] = {}
    backend.reset(setup.q_init)
    start = backend.poses()
    res0 = _residuals(setup, start, setup.polygon.center)
    entries[mid] = (start.q, start.pcom - setup.polygon.center, np.array(res0), 0)
    for direction in (1, -1):
        backend.reset(setup.q_init)
        for k in range(mid + direction, mid + direction * (mid + 1), direction):
            target = setup.polygon.target(grid[k] * unit)
            reached = _reach(setup, backend, target, tol, foot_tol, max_iter)
            if reached is None:
                break
            poses, res, it = reached
            entries[k] = (poses.q, poses.pcom - setup.polygon.center, np.array(res), it)
    keys = sorted(entries)
    if len(keys) == 1:
        raise SolverError(
            f"synergy {AXES[axis]}: not even the first table entry (s = +-{grid[mid + 1]:.3g}) "
            "was reached with the feet in place"
        )
    rows = [entries[k] for k in keys]
    return SynergyTable(
        axis=axis, s=grid[keys],
        offsets=np.array([r[0] for r in rows]) - setup.q_init,
        pcom=np.array([r[1] for r in rows]), residuals=np.array([r[2] for r in rows]),
        iterations=np.array([r[3] for r in rows], dtype=float),
    )
