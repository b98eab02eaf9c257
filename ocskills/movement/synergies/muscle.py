r"""Synchronous (spatial) muscle synergies, ch. 5.1 (d'Avella and Bizzi, 2005).

A ``K``-dimensional linear basis of the ``D``-dimensional action space (``K << D``): the action
(muscle activation) at time ``t`` is

.. math:: \mathbf a(t) = \mathbf M \mathbf c(t),

with the synergy matrix :math:`\mathbf M` (D x K; each column one synergy) and the synergy
coefficients :math:`\mathbf c(t)` (K,). Stacking ``N`` samples as columns,
:math:`\mathbf A \approx \mathbf M \mathbf C` with ``A`` (D, N) and ``C`` (K, N).

Synergies are extracted from data:

- muscle activations are non-negative, and so are synergies and coefficients: non-negative matrix
  factorisation (:func:`fit_synergies_nmf`, :class:`sklearn.decomposition.NMF` with the
  Frobenius loss :math:`\min_{M, C \ge 0} \|A - M C\|_F^2`);
- signed data (joint angles, torques): the rank-``K`` least-squares optimum
  (:func:`fit_synergies_pca`, truncated SVD, Eckart-Young; principal components without removing
  the mean, so that ``a = M c`` holds without an offset).

The number of synergies is chosen with the variance accounted for (d'Avella et al., 2003),

.. math:: \mathrm{VAF} = 1 - \frac{\|\mathbf A - \hat{\mathbf A}\|_F^2}{\|\mathbf A\|_F^2},

as the smallest ``K`` whose VAF reaches a threshold (:func:`vaf_curve`,
:func:`choose_n_synergies`). Synergies are returned with unit-norm columns (the scale is moved
into the coefficients), which makes them comparable across fits (:func:`match_synergies`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linear_sum_assignment, nnls

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import FloatArray, check_array
from ocskills.core.types import IntArray

Method = Literal["nmf", "pca"]


@dataclass(frozen=True)
class SynergyFit:
    """Synergies fitted to data ``A`` (D, N).

    Attributes
    ----------
    M : ndarray, shape (D, K)
        Synergy matrix, unit-norm columns.
    C : ndarray, shape (K, N)
        Coefficients, ``A ~ M C``.
    vaf : float
        Variance accounted for of the reconstruction (see :func:`vaf`).
    converged : bool
        The solver met its tolerance (always ``True`` for the SVD).
    """

    M: FloatArray
    C: FloatArray
    vaf: float
    converged: bool = True

    @property
    def n_synergies(self) -> int:
        """``K``."""
        return int(self.M.shape[1])

    def activation(self, c: ArrayLike) -> FloatArray:
        """``a = M c``: (D,) for ``c`` (K,) or (D, N) for ``c`` (K, N)."""
        return synchronous_activation(self.M, c)


def _check_data(A: ArrayLike, nonnegative: bool) -> FloatArray:
    """Finite data (D, N) with D, N >= 1, non-negative if required."""
    Aa = check_array("A", A, ndim=2)
    if Aa.shape[0] < 1 or Aa.shape[1] < 1:
        raise ShapeError("A", (None, None), Aa.shape)
    if nonnegative and np.any(Aa < 0.0):
        i = int(np.flatnonzero(Aa < 0.0)[0])
        raise BoundsError(
            f"non-negative synergies need non-negative data (muscle activations); A has a "
            f"negative entry {Aa.flat[i]:g} at flat index {i}; use method 'pca' for signed data"
        )
    return Aa


def _check_k(n_synergies: int, A: FloatArray) -> int:
    """``1 <= K <= min(D, N)``."""
    k_max = min(A.shape)
    if isinstance(n_synergies, bool) or not isinstance(n_synergies, int | np.integer) or not (
        1 <= n_synergies <= k_max
    ):
        raise ConfigError(
            f"n_synergies must be an integer in 1..{k_max} (min of data shape {A.shape}), "
            f"got {n_synergies!r}"
        )
    return int(n_synergies)


def synchronous_activation(M: ArrayLike, c: ArrayLike) -> FloatArray:
    r"""Activations :math:`\mathbf a = \mathbf M \mathbf c` (ch. 5.1).

    Parameters
    ----------
    M : array_like, shape (D, K)
        Synergy matrix.
    c : array_like, shape (K,) or (K, N)
        Coefficients of one sample or of ``N`` samples.

    Returns
    -------
    ndarray, shape (D,) or (D, N)
    """
    Ma = check_array("M", M, ndim=2)
    ca = check_array("c", c)
    if ca.ndim not in (1, 2) or ca.shape[0] != Ma.shape[1]:
        raise ShapeError("c", (Ma.shape[1],) + (None,) * max(ca.ndim - 1, 0), ca.shape)
    return np.asarray(Ma @ ca)


def vaf(A: ArrayLike, A_hat: ArrayLike) -> float:
    r"""Variance accounted for, :math:`1 - \|A - \hat A\|_F^2 / \|A\|_F^2` (uncentered).

    Parameters
    ----------
    A, A_hat : array_like, same shape
        Data and reconstruction.

    Raises
    ------
    ConfigError
        If ``A`` is identically zero (the VAF is undefined).
    """
    Aa = check_array("A", A)
    Ah = check_array("A_hat", A_hat, Aa.shape)
    total = float(np.sum(Aa**2))
    if total == 0.0:
        raise ConfigError("the VAF is undefined for all-zero data A")
    return 1.0 - float(np.sum((Aa - Ah) ** 2)) / total


def _normalize(M: FloatArray, C: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit-norm columns of ``M``; the scale moves into the rows of ``C`` (``M C`` unchanged)."""
    norms = np.linalg.norm(M, axis=0)
    scale = np.where(norms > 0.0, norms, 1.0)
    return M / scale, C * scale[:, None]


def fit_synergies_nmf(
    A: ArrayLike,
    n_synergies: int,
    seed: SeedLike = 0,
    max_iter: int = 2000,
    tol: float = 1e-6,
) -> SynergyFit:
    r"""Non-negative synergies :math:`\min_{M, C \ge 0} \|A - M C\|_F^2` by NMF.

    Wraps :class:`sklearn.decomposition.NMF` (coordinate descent, NNDSVDA initialization) on
    :math:`A^T \approx C^T M^T` (samples as rows).

    Parameters
    ----------
    A : array_like, shape (D, N)
        Non-negative activations, one column per sample.
    n_synergies : int
        ``K`` with ``1 <= K <= min(D, N)``.
    seed : int or Generator
        Seed of the solver's random tie-breaking.
    max_iter : int
        Iteration limit of the solver.
    tol : float
        Solver tolerance.

    Returns
    -------
    SynergyFit
        ``M`` (D, K) with unit-norm columns, ``C`` (K, N) >= 0.

    Raises
    ------
    BoundsError
        Negative entries in ``A``.
    ShapeError, NonFiniteError, ConfigError
        Bad shape, non-finite data or an invalid ``K``.
    """
    from sklearn.decomposition import NMF  # imported here: scikit-learn takes ~1 s to import
    from sklearn.exceptions import ConvergenceWarning

    Aa = _check_data(A, nonnegative=True)
    k = _check_k(n_synergies, Aa)
    if not np.any(Aa > 0.0):
        raise ConfigError("NMF needs data with at least one positive entry; A is all zero")
    state = int(make_rng(seed).integers(2**31 - 1))
    model = NMF(n_components=k, init="nndsvda", solver="cd", beta_loss="frobenius",
                max_iter=int(max_iter), tol=float(tol), random_state=state)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        Ct = model.fit_transform(Aa.T)
    M, C = _normalize(np.asarray(model.components_.T, dtype=np.float64),
                      np.asarray(Ct.T, dtype=np.float64))
    return SynergyFit(M, C, vaf(Aa, M @ C), bool(model.n_iter_ < max_iter))


def fit_synergies_pca(A: ArrayLike, n_synergies: int) -> SynergyFit:
    r"""Signed synergies: the rank-``K`` least-squares optimum :math:`\min \|A - M C\|_F^2`.

    With the SVD :math:`A = U S V^T`, :math:`M = U_{:K}` (orthonormal columns, signs chosen so
    that each column's largest entry is positive) and :math:`C = M^T A`.

    Parameters
    ----------
    A : array_like, shape (D, N)
        Signed data, one column per sample.
    n_synergies : int
        ``K`` with ``1 <= K <= min(D, N)``.

    Returns
    -------
    SynergyFit
    """
    Aa = _check_data(A, nonnegative=False)
    k = _check_k(n_synergies, Aa)
    U, _, _ = np.linalg.svd(Aa, full_matrices=False)
    M = U[:, :k]
    signs = np.sign(M[np.argmax(np.abs(M), axis=0), np.arange(k)])
    M = M * np.where(signs == 0.0, 1.0, signs)
    C = M.T @ Aa
    return SynergyFit(M, C, vaf(Aa, M @ C))


def fit_synergies(A: ArrayLike, n_synergies: int, method: Method = "nmf", seed: SeedLike = 0
                  ) -> SynergyFit:
    """Dispatch to :func:`fit_synergies_nmf` (``"nmf"``) or :func:`fit_synergies_pca`."""
    if method == "nmf":
        return fit_synergies_nmf(A, n_synergies, seed=seed)
    if method == "pca":
        return fit_synergies_pca(A, n_synergies)
    raise ConfigError(f"method must be 'nmf' (non-negative data) or 'pca' (signed), got {method!r}")


def synergy_coefficients(M: ArrayLike, A: ArrayLike, nonnegative: bool = True) -> FloatArray:
    r"""Coefficients of data ``A`` (D, N) for given synergies ``M`` (D, K).

    Per sample :math:`\mathbf c = \arg\min_{\mathbf c \ge 0} \|\mathbf a - M \mathbf c\|^2`
    (``scipy.optimize.nnls``) if ``nonnegative``, otherwise ordinary least squares.

    Returns
    -------
    ndarray, shape (K, N)
    """
    Ma = check_array("M", M, ndim=2)
    Aa = _check_data(A, nonnegative=nonnegative)
    if Aa.shape[0] != Ma.shape[0]:
        raise ShapeError("A", (Ma.shape[0], None), Aa.shape)
    if not nonnegative:
        return np.asarray(np.linalg.lstsq(Ma, Aa, rcond=None)[0])
    return np.stack([nnls(Ma, Aa[:, j])[0] for j in range(Aa.shape[1])], axis=1)


def vaf_curve(A: ArrayLike, max_synergies: int, method: Method = "nmf", seed: SeedLike = 0
              ) -> FloatArray:
    """VAF of the fits with ``K = 1 .. max_synergies`` synergies, shape (max_synergies,)."""
    Aa = _check_data(A, nonnegative=method == "nmf")
    k_max = _check_k(max_synergies, Aa)
    return np.array([fit_synergies(Aa, k, method, seed).vaf for k in range(1, k_max + 1)])


def choose_n_synergies(A: ArrayLike, threshold: float = 0.9, method: Method = "nmf",
                       seed: SeedLike = 0, max_synergies: int | None = None) -> int:
    """Smallest ``K`` whose fit has ``VAF >= threshold`` (``min(D, N)`` reaches VAF = 1).

    Raises
    ------
    ConfigError
        ``threshold`` outside (0, 1], or no ``K <= max_synergies`` reaches it.
    """
    if not (0.0 < threshold <= 1.0):
        raise ConfigError(f"threshold must be a VAF in (0, 1], got {threshold}")
    Aa = _check_data(A, nonnegative=method == "nmf")
    k_max = _check_k(min(Aa.shape) if max_synergies is None else max_synergies, Aa)
    for k in range(1, k_max + 1):
        if fit_synergies(Aa, k, method, seed).vaf >= threshold - 1e-12:
            return k
    raise ConfigError(f"no number of synergies up to {k_max} reaches VAF {threshold}")


def match_synergies(M_ref: ArrayLike, M_est: ArrayLike) -> tuple[IntArray, FloatArray]:
    r"""Pair estimated with reference synergies, up to permutation and scaling.

    Maximizes the summed cosine similarity
    :math:`s_{ij} = m^{ref}_i \cdot m^{est}_j / (\|m^{ref}_i\| \|m^{est}_j\|)` over
    permutations (Hungarian algorithm, ``scipy.optimize.linear_sum_assignment``).

    Parameters
    ----------
    M_ref, M_est : array_like, shape (D, K)
        Synergies as columns (time-varying synergies flattened to columns work the same way).

    Returns
    -------
    perm : ndarray of int, shape (K,)
        ``M_est[:, perm[i]]`` matches ``M_ref[:, i]``.
    similarity : ndarray, shape (K,)
        Cosine similarity of each matched pair (1 = identical up to a positive scale).
    """
    R = check_array("M_ref", M_ref, ndim=2)
    E = check_array("M_est", M_est, R.shape)
    nr, ne = np.linalg.norm(R, axis=0), np.linalg.norm(E, axis=0)
    if np.any(nr == 0.0) or np.any(ne == 0.0):
        raise ConfigError("synergies to match must be non-zero columns")
    S = (R / nr).T @ (E / ne)
    rows, cols = linear_sum_assignment(-S)
    perm = cols[np.argsort(rows)]
    return perm.astype(np.int64), S[np.arange(R.shape[1]), perm]
