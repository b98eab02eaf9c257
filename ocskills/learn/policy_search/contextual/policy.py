r"""Conditional policies over movement parameters, ``pi(w | s)`` (thesis ch. 9.4, eq. (10.20)).

A contextual search learns a policy that maps a situation (context) ``s`` of shape
(context_dim,), e.g. the cannon's target distance and wind or a push force, to a distribution
over the parameters ``w`` (dim,) of a movement primitive. :class:`LinearGaussianPolicy` is the
conditional Gaussian that RWR fits and that conditioning VIP's joint Gaussian over ``[s; w]``
yields:

.. math:: \pi(w \mid s) = \mathcal N\big(w \mid A \phi(s), \Sigma\big), \qquad
          \phi(s) = [1; s].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

__all__ = ["ConditionalPolicy", "LinearGaussianPolicy", "context_features"]


@runtime_checkable
class ConditionalPolicy(Protocol):
    """A distribution ``pi(w | s)`` over parameters given a context."""

    def mean(self, contexts: ArrayLike) -> FloatArray:
        """Mean parameters per context: (n, dim) for contexts (n, context_dim)."""
        ...

    def sample(self, contexts: ArrayLike, rng: np.random.Generator) -> FloatArray:
        """One parameter vector per context, shape (n, dim)."""
        ...


def context_features(contexts: ArrayLike, context_dim: int) -> FloatArray:
    """``phi(s) = [1; s]`` per row, shape (n, 1 + context_dim), for contexts (n, context_dim).

    Raises
    ------
    ShapeError
        ``contexts`` is not (n, context_dim) with ``n >= 1``.
    NonFiniteError
        A context holds NaN or inf.
    """
    s = check_array("contexts", contexts, (None, context_dim))
    if s.shape[0] < 1:
        raise ShapeError("contexts", (None, context_dim), s.shape)
    return np.hstack([np.ones((s.shape[0], 1)), s])


@dataclass(frozen=True, eq=False)
class LinearGaussianPolicy:
    """``pi(w | s) = N(w | A [1; s], Sigma)`` in parameter units.

    Attributes
    ----------
    gain : ndarray, shape (dim, 1 + context_dim)
        ``A = [b, M]``: the offset ``b`` (dim,) and the context gain ``M`` (dim, context_dim).
    covariance : ndarray, shape (dim, dim)
        ``Sigma``, symmetric positive semi-definite.

    Raises
    ------
    ShapeError
        Shapes that do not fit each other.
    BoundsError
        ``covariance`` is not symmetric or has a negative eigenvalue.
    """

    gain: FloatArray
    covariance: FloatArray
    _factor: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        gain = check_array("gain", self.gain, ndim=2)
        if gain.shape[1] < 1:
            raise ShapeError("gain", (None, None), gain.shape)
        dim = gain.shape[0]
        cov = check_array("covariance", self.covariance, (dim, dim))
        scale = max(1.0, float(np.max(np.abs(cov))))
        if not np.allclose(cov, cov.T, rtol=0.0, atol=1e-12 * scale):
            raise BoundsError("covariance must be symmetric")
        eig, vec = np.linalg.eigh(0.5 * (cov + cov.T))
        if eig.min() < -1e-10 * scale:
            raise BoundsError(
                f"covariance must be positive semi-definite, smallest eigenvalue {eig.min():g}"
            )
        object.__setattr__(self, "gain", gain)
        object.__setattr__(self, "covariance", cov)
        object.__setattr__(self, "_factor", vec * np.sqrt(np.maximum(eig, 0.0)))

    @property
    def dim(self) -> int:
        """Number of parameters."""
        return int(self.gain.shape[0])

    @property
    def context_dim(self) -> int:
        """Number of context variables."""
        return int(self.gain.shape[1] - 1)

    @property
    def offset(self) -> FloatArray:
        """``b``, shape (dim,)."""
        return self.gain[:, 0].copy()

    @property
    def context_gain(self) -> FloatArray:
        """``M``, shape (dim, context_dim)."""
        return self.gain[:, 1:].copy()

    def mean(self, contexts: ArrayLike) -> FloatArray:
        """``A [1; s]`` per context, shape (n, dim), for contexts (n, context_dim)."""
        return context_features(contexts, self.context_dim) @ self.gain.T

    def sample(self, contexts: ArrayLike, rng: np.random.Generator) -> FloatArray:
        """``w_i ~ N(A [1; s_i], Sigma)``, shape (n, dim)."""
        mu = self.mean(contexts)
        return mu + rng.standard_normal(mu.shape) @ self._factor.T

    def log_density(self, contexts: ArrayLike, params: ArrayLike) -> FloatArray:
        """``log pi(w_i | s_i)``, shape (n,) (``Sigma`` must be positive definite).

        Raises
        ------
        BoundsError
            ``Sigma`` is singular.
        """
        mu = self.mean(contexts)
        w = check_array("params", params, mu.shape)
        try:
            chol = np.linalg.cholesky(self.covariance)
        except np.linalg.LinAlgError as exc:
            raise BoundsError("log_density needs a positive definite covariance") from exc
        z = np.linalg.solve(chol, (w - mu).T)
        logdet = 2.0 * np.sum(np.log(np.diag(chol)))
        return np.asarray(-0.5 * (np.sum(z * z, axis=0) + logdet + self.dim * np.log(2 * np.pi)))
