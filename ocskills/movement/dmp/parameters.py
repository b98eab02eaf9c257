r"""The DMP policy parameter vector of the thesis (appendix of ch. 8, Table 8.3).

``theta = [w_1, ..., w_D, k_pos, k_vel]``: the ``K`` forcing term weights of each of the ``D``
DoFs stacked DoF by DoF, then the ``D`` position gains and the ``D`` velocity gains of the
tracking controller, ``K D + 2 D`` entries. Bounds of the policy search (Table 8.3):
``w in [-100, 100]``, ``k_pos, k_vel in [0, 100]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array

#: Table 8.3: (lower, upper) bounds of the weights ``w`` and the gains ``k_pos``, ``k_vel``.
DMP_PARAMETER_BOUNDS: dict[str, tuple[float, float]] = {
    "w": (-100.0, 100.0),
    "k_pos": (0.0, 100.0),
    "k_vel": (0.0, 100.0),
}


def _positive_int(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ConfigError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def parameter_size(n_dofs: int, n_basis: int) -> int:
    """``K D + 2 D``, the length of ``theta``."""
    return _positive_int("n_dofs", n_dofs) * (_positive_int("n_basis", n_basis) + 2)


def dmp_parameter_bounds(n_dofs: int, n_basis: int) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds of ``theta`` (each (K D + 2 D,)) from Table 8.3."""
    n_w = parameter_size(n_dofs, n_basis) - 2 * n_dofs
    parts = [("w", n_w), ("k_pos", n_dofs), ("k_vel", n_dofs)]
    lower = np.concatenate([np.full(n, DMP_PARAMETER_BOUNDS[k][0]) for k, n in parts])
    upper = np.concatenate([np.full(n, DMP_PARAMETER_BOUNDS[k][1]) for k, n in parts])
    return lower, upper


def describe_index(index: int, n_dofs: int, n_basis: int) -> str:
    """Human-readable name of ``theta[index]``, e.g. ``"w[1, 3]"`` or ``"k_vel[0]"``."""
    n_w = n_dofs * n_basis
    if index < n_w:
        return f"w[{index // n_basis}, {index % n_basis}] (weight {index % n_basis} of DoF " \
               f"{index // n_basis})"
    if index < n_w + n_dofs:
        return f"k_pos[{index - n_w}]"
    return f"k_vel[{index - n_w - n_dofs}]"


@dataclass(frozen=True)
class DmpParameters:
    """Forcing term weights and tracking gains of a DMP policy.

    Attributes
    ----------
    weights : ndarray, shape (n_dofs, n_basis)
        ``w_d`` of each DoF (dimensionless for the pastor and schaal-unscaled forms: ``f`` is in
        [unit], the same as ``y``; per unit amplitude for schaal).
    k_pos : ndarray, shape (n_dofs,)
        Position gains [1/s^2] (acceleration tracking) or [Nm/rad] (torque PD).
    k_vel : ndarray, shape (n_dofs,)
        Velocity gains [1/s] or [Nm s/rad].
    """

    weights: FloatArray
    k_pos: FloatArray
    k_vel: FloatArray

    def __post_init__(self) -> None:
        w = check_array("weights", self.weights, ndim=2)
        if w.shape[0] < 1 or w.shape[1] < 1:
            raise ShapeError("weights", (None, None), w.shape)
        n = w.shape[0]
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "k_pos", check_array("k_pos", self.k_pos, (n,)))
        object.__setattr__(self, "k_vel", check_array("k_vel", self.k_vel, (n,)))

    @property
    def n_dofs(self) -> int:
        """Number of DoFs ``D``."""
        return int(self.weights.shape[0])

    @property
    def n_basis(self) -> int:
        """Basis functions per DoF ``K``."""
        return int(self.weights.shape[1])

    def to_vector(self) -> FloatArray:
        """``theta = [w_1, ..., w_D, k_pos, k_vel]`` (K D + 2 D,)."""
        return np.concatenate([self.weights.ravel(), self.k_pos, self.k_vel])

    @classmethod
    def from_vector(
        cls, theta: ArrayLike, n_dofs: int, n_basis: int, check_bounds: bool = True
    ) -> DmpParameters:
        """Split ``theta`` (K D + 2 D,) into weights and gains.

        Parameters
        ----------
        theta : array_like, shape (n_dofs * (n_basis + 2),)
            The parameter vector.
        n_dofs, n_basis : int
            ``D`` and ``K``.
        check_bounds : bool
            Require every entry inside the bounds of Table 8.3 (:data:`DMP_PARAMETER_BOUNDS`).

        Raises
        ------
        ShapeError
            Wrong length.
        BoundsError
            A NaN entry or (``check_bounds``) an entry outside its bounds; the message names
            the index, the parameter and the valid range.
        NonFiniteError
            An infinite or NaN entry with ``check_bounds=False``.
        """
        size = parameter_size(n_dofs, n_basis)
        arr = check_array("theta", theta, ndim=1, finite=False)
        if arr.shape != (size,):
            raise ShapeError(f"theta (K D + 2 D for D={n_dofs}, K={n_basis})", (size,), arr.shape)
        lower, upper = dmp_parameter_bounds(n_dofs, n_basis)
        bad = np.flatnonzero(np.isnan(arr))
        if check_bounds and not bad.size:
            bad = np.flatnonzero((arr < lower) | (arr > upper))
        if bad.size:
            i = int(bad[0])
            raise BoundsError(
                f"theta[{i}] = {arr[i]:g} ({describe_index(i, n_dofs, n_basis)}) must lie in "
                f"[{lower[i]:g}, {upper[i]:g}]"
                + (f"; {bad.size} entries are invalid" if bad.size > 1 else "")
            )
        arr = check_array("theta", arr, (size,))
        n_w = n_dofs * n_basis
        return cls(arr[:n_w].reshape(n_dofs, n_basis).copy(), arr[n_w:n_w + n_dofs].copy(),
                   arr[n_w + n_dofs:].copy())
