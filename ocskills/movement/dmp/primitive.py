r"""Dynamic Movement Primitives (thesis ch. 5.2.1 and the appendix of ch. 8): pure functions.

Notation (one DMP per degree of freedom ``d = 1 .. D``, vectorised over the DoFs):

- canonical system ``tau sd = -alpha_s s``, ``s(0) = 1``; solved exactly,
  ``s(t) = exp(-alpha_s t / tau)``;
- transformation system ``tau zd = h(y, z, s) + forcing``, ``tau yd = z``, i.e. the desired
  acceleration ``ydd = zd / tau``; three forms (``DmpConfig.form``):

  ``"pastor"`` (the form of the thesis' appendix of ch. 8, after Pastor et al. 2009)
      ``tau zd = alpha_z beta_z (g - y) - alpha_z z - alpha_z beta_z (g - y0) s + f(s)``.
      Pastor et al. write ``K (g - y) - D z - K (g - y0) s + K f(s)`` with ``K = alpha_z beta_z``,
      ``D = alpha_z``; their ``f`` is ours divided by ``K`` (the weights scale by ``K``).
  ``"schaal"`` (the original DMP, Schaal et al. 2003, Ijspeert et al. 2002/2013, with the
  forcing term scaled by the movement amplitude; written with the first-order canonical system)
      ``tau zd = alpha_z (beta_z (g - y) - z) + (g - y0) f(s)``. Pastor et al. 2009 list its
      problems: ``f`` vanishes for ``g = y0``, explodes for a small demonstrated ``g - y0`` and
      mirrors the shape when ``g - y0`` changes sign.
  ``"schaal-unscaled"`` (the equation of thesis ch. 5.2.1)
      ``tau zd = alpha_z (beta_z (g - y) - z) + f(s)``.

- forcing term per DoF (thesis ch. 5.2.1 and appendix), ``K`` Gaussian basis functions

  .. math:: f_d(s) = \frac{\sum_i \Psi_i(s) w_{d,i} s}{\sum_i \Psi_i(s)}, \qquad
            \Psi_i(s) = \exp\!\left(-\frac{(s - c_i)^2}{2 \sigma_i^2}\right).

Centers ``c_i`` are equally spaced in the phase range ``[s(T), 1]`` as the thesis states
(``spacing="phase"``), or equally spaced in time, ``c_i = s(t_i)`` (``spacing="time"``, the
usual choice of Ijspeert et al. 2013 and movement_primitives). Widths as customary
(movement_primitives, Ijspeert et al.): ``1 / (2 sigma_i^2) = 1 / (c_{i+1} - c_i)^2``, i.e.
``sigma_i = |c_{i+1} - c_i| / sqrt(2)``, the last width equal to the one before.

Integration (one step, rollout) is in :mod:`ocskills.movement.dmp.integration`. Units: ``y`` in
the joint's unit ([rad] or [m]), ``yd`` [unit/s], ``ydd`` [unit/s^2], ``tau`` [s], ``t`` [s].

References: S. Schaal, J. Peters, J. Nakanishi, A. Ijspeert (2003), Control, planning, learning,
and imitation with dynamic movement primitives, IROS workshop; P. Pastor, H. Hoffmann,
T. Asfour, S. Schaal (2009), Learning and generalization of motor skills by learning from
demonstration, ICRA, doi:10.1109/ROBOT.2009.5152385.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.shapes import FloatArray

DMP_FORMS = ("pastor", "schaal", "schaal-unscaled")
BASIS_SPACINGS = ("phase", "time")


#: Most basis functions a DMP may have (the thesis uses 10): imitation holds a
#: (steps x n_basis) feature matrix, and beyond this the fit is ill-posed for any sampling.
MAX_BASIS = 1000


@dataclass(frozen=True)
class DmpConfig:
    """Constants of a DMP (thesis Tables 8.2 and 8.5 give ``K, alpha_s, alpha_z, beta_z, tau``).

    Attributes
    ----------
    n_basis : int
        Number ``K`` of Gaussian basis functions per DoF.
    alpha_s : float
        Canonical system constant (dimensionless).
    alpha_z, beta_z : float
        Transformation system constants (dimensionless).
    tau : float
        Temporal scaling factor [s].
    duration : float
        Movement duration ``T`` [s] over which the basis centers are spread.
    form : {"pastor", "schaal", "schaal-unscaled"}
        Transformation system (see the module docstring).
    spacing : {"phase", "time"}
        Centers equally spaced in phase (thesis) or in time.
    """

    n_basis: int = 10
    alpha_s: float = 1.0
    alpha_z: float = 2.0
    beta_z: float = 0.9
    tau: float = 0.1
    duration: float = 0.5
    form: str = "pastor"
    spacing: str = "phase"

    def __post_init__(self) -> None:
        if isinstance(self.n_basis, bool) or not isinstance(self.n_basis, int | np.integer) \
                or not 1 <= self.n_basis <= MAX_BASIS:
            raise ConfigError(
                f"n_basis must be an integer in [1, {MAX_BASIS}], got {self.n_basis!r}"
            )
        for key in ("alpha_s", "alpha_z", "beta_z", "tau", "duration"):
            value = getattr(self, key)
            if not (isinstance(value, int | float | np.floating | np.integer)
                    and np.isfinite(value) and value > 0):
                raise ConfigError(f"DMP constant {key} must be a positive finite number, "
                                  f"got {value!r}")
        if self.form not in DMP_FORMS:
            raise ConfigError(f"unknown DMP form {self.form!r}; valid forms: {DMP_FORMS}")
        if self.spacing not in BASIS_SPACINGS:
            raise UnknownNameError("DMP basis spacing", str(self.spacing), BASIS_SPACINGS)

    @cached_property
    def centers(self) -> FloatArray:
        """Basis centers ``c_i`` (K,) in phase units (read-only, computed once)."""
        return _read_only(basis_centers(self.n_basis, self.alpha_s, self.tau, self.duration,
                                        self.spacing))

    @cached_property
    def widths(self) -> FloatArray:
        """Basis widths ``sigma_i`` (K,) in phase units (read-only, computed once)."""
        return _read_only(basis_widths(self.centers, self.alpha_s, self.tau, self.duration))


#: Table 8.2 (via-point task): K = 10, alpha_s = 1, alpha_z = 2, beta_z = 0.9, tau = 0.1 s;
#: T = 0.5 s.
VIAPOINT_DMP_CONFIG = DmpConfig(10, 1.0, 2.0, 0.9, 0.1, 0.5)
#: Table 8.5 (balancing task): K = 10, alpha_s = 1, alpha_z = 5, beta_z = 5, tau = 1 s; T = 5 s.
BALANCE_DMP_CONFIG = DmpConfig(10, 1.0, 5.0, 5.0, 1.0, 5.0)


# -- canonical system and basis ----------------------------------------------------------------
def phase(t: ArrayLike, alpha_s: float, tau: float) -> FloatArray:
    """Exact solution ``s(t) = exp(-alpha_s t / tau)`` of ``tau sd = -alpha_s s``, ``s(0) = 1``.

    ``t`` [s] any shape; returns the same shape.
    """
    return np.asarray(np.exp(-alpha_s * np.asarray(t, dtype=np.float64) / tau))


def basis_centers(
    n_basis: int, alpha_s: float, tau: float, duration: float, spacing: str = "phase"
) -> FloatArray:
    """Centers ``c_i`` (n_basis,), from ``1`` down to ``s(duration)``.

    ``"phase"``: ``c = linspace(1, s(T), K)``; ``"time"``: ``c = s(linspace(0, T, K))``. With a
    single basis function the center is the midpoint of ``[s(T), 1]`` (phase) or ``1`` (time).
    """
    s_end = float(phase(duration, alpha_s, tau))
    if spacing == "phase":
        if n_basis == 1:
            return np.array([0.5 * (1.0 + s_end)])
        return np.linspace(1.0, s_end, n_basis)
    if spacing == "time":
        return phase(np.linspace(0.0, duration, n_basis), alpha_s, tau)
    raise UnknownNameError("DMP basis spacing", str(spacing), BASIS_SPACINGS)


def basis_widths(centers: FloatArray, alpha_s: float, tau: float, duration: float) -> FloatArray:
    """Widths ``sigma_i = |c_{i+1} - c_i| / sqrt(2)`` (K,), the last repeated.

    A single basis function gets ``sigma = 1 - s(T)`` (it covers the whole phase range).
    """
    if centers.size == 1:
        return np.array([1.0 - float(phase(duration, alpha_s, tau))])
    gaps = np.abs(np.diff(centers))
    return np.append(gaps, gaps[-1]) / np.sqrt(2.0)


def basis_functions(s: ArrayLike, centers: FloatArray, widths: FloatArray) -> FloatArray:
    """``Psi_i(s) = exp(-(s - c_i)^2 / (2 sigma_i^2))``, shape ``s.shape + (K,)``."""
    sa = np.asarray(s, dtype=np.float64)[..., None]
    return np.asarray(np.exp(-0.5 * ((sa - centers) / widths) ** 2))


def forcing_features(s: ArrayLike, centers: FloatArray, widths: FloatArray) -> FloatArray:
    """Normalized features ``phi_i(s) = Psi_i(s) s / sum_j Psi_j(s)``, shape ``s.shape + (K,)``.

    ``f_d(s) = phi(s) . w_d``. Far from every center the Gaussians underflow; the normalization
    then uses the nearest center (the limit of the ratio), so the features stay finite.
    """
    sa = np.asarray(s, dtype=np.float64)
    d2 = -0.5 * ((sa[..., None] - centers) / widths) ** 2
    psi = np.exp(d2 - d2.max(axis=-1, keepdims=True))  # ratio unchanged, no 0 / 0
    return np.asarray(psi * sa[..., None] / psi.sum(axis=-1, keepdims=True))


def forcing_term(
    s: ArrayLike, weights: FloatArray, centers: FloatArray, widths: FloatArray
) -> FloatArray:
    """``f(s)`` for every DoF, shape ``s.shape + (n_dofs,)``; ``weights`` (n_dofs, K)."""
    return np.asarray(forcing_features(s, centers, widths) @ weights.T)


# -- transformation system ---------------------------------------------------------------------
def drive(
    t: ArrayLike, start: FloatArray, goal: FloatArray, weights: FloatArray, config: DmpConfig
) -> FloatArray:
    r"""The state-independent part ``b(t)`` of the acceleration, shape ``t.shape + (n_dofs,)``.

    The transformation system is linear in ``(y, yd)``:
    ``ydd = (alpha_z beta_z / tau^2) (g - y) - (alpha_z / tau) yd + b(t)`` with
    ``b = f(s) / tau^2`` (schaal-unscaled), ``(g - y0) f(s) / tau^2`` (schaal) or
    ``(f(s) - alpha_z beta_z (g - y0) s) / tau^2`` (pastor), ``s = s(t)``.
    """
    s = phase(t, config.alpha_s, config.tau)
    return drive_from_features(s, forcing_features(s, config.centers, config.widths), start,
                               goal, weights, config)


def drive_from_features(s: FloatArray, phi: FloatArray, start: FloatArray, goal: FloatArray,
                        weights: FloatArray, config: DmpConfig) -> FloatArray:
    """:func:`drive` of given phases ``s`` and their features ``phi = forcing_features(s)``.

    The same arithmetic (``f = phi w^T``), for callers that evaluate the features once.
    """
    f = np.asarray(phi @ weights.T)
    amplitude = goal - start
    if config.form == "schaal":
        f = f * amplitude
    elif config.form == "pastor":
        f = f - config.alpha_z * config.beta_z * amplitude * s[..., None]
    return np.asarray(f / config.tau**2)


def acceleration(
    y: FloatArray, yd: FloatArray, goal: FloatArray, b: FloatArray, config: DmpConfig
) -> FloatArray:
    """``ydd = zd / tau = (alpha_z beta_z (g - y) - alpha_z tau yd) / tau^2 + b`` (n_dofs,)."""
    tau = config.tau
    return np.asarray(config.alpha_z * (config.beta_z * (goal - y) - tau * yd) / tau**2 + b)


def _read_only(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


def _check_dt(dt: float) -> float:
    if not (isinstance(dt, int | float | np.floating) and np.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be a positive finite time step [s], got {dt!r}")
    return float(dt)
