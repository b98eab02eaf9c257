"""LWR as a :class:`~ocskills.learn.regression.base.Regressor` of a scalar function.

A thin class over :func:`~ocskills.learn.regression.lwr.build_index` and
:func:`~ocskills.learn.regression.lwr.lwr_predict`: the kernel is given by the thesis' metric
``D`` (``w_i(z) = exp(-(z_i - z)^T D (z_i - z))``, ch. 4.4), e.g. ``diag(D, D_A)`` for the
state-action kernel of the Q-function, eq. (4.15); sample weights give the weighted fit of
eq. (4.16).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.types import FloatArray
from ocskills.learn.regression.lwr import (
    DEFAULT_RIDGE,
    DEFAULT_WEIGHT_CUTOFF,
    LwrIndex,
    build_index,
    lwr_predict,
    metric_bandwidth,
)


@dataclass(frozen=True)
class LwrFunction:
    """A fitted LWR function ``f(z)`` (scalar).

    Attributes
    ----------
    index : LwrIndex
        Data, KD-tree and prior.
    neighbours : int or None
        ``k`` per local fit (``None``: the LWR default).
    ridge, weight_cutoff : float
        See :func:`~ocskills.learn.regression.lwr.lwr_predict`.
    """

    index: LwrIndex
    neighbours: int | None = None
    ridge: float = DEFAULT_RIDGE
    weight_cutoff: float = DEFAULT_WEIGHT_CUTOFF

    def predict(self, inputs: FloatArray) -> FloatArray:
        """``f(z)`` at inputs (Q, d); returns (Q,)."""
        if np.shape(inputs)[0] == 0:
            return np.zeros(0)
        pred = lwr_predict(
            self.index, inputs, k=self.neighbours, weight_cutoff=self.weight_cutoff,
            ridge=self.ridge,
        )
        return pred.value[:, 0]


@dataclass(frozen=True)
class LwrRegression:
    """Locally weighted regression with the Gaussian kernel of metric ``D`` (ch. 4.4).

    Parameters
    ----------
    metric : array_like, shape (d,) or (d, d)
        Diagonal positive definite ``D`` [1 / input unit^2].
    neighbours : int, optional
        ``k`` nearest neighbours per local fit.
    ridge : float
        Ridge ``lambda`` towards the (weighted) global linear fit.
    weight_cutoff : float
        Kernel weights below this are ignored.
    """

    metric: ArrayLike
    neighbours: int | None = None
    ridge: float = DEFAULT_RIDGE
    weight_cutoff: float = DEFAULT_WEIGHT_CUTOFF
    bandwidth: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "bandwidth", metric_bandwidth(self.metric))

    def fit(
        self, inputs: FloatArray, targets: FloatArray, sample_weight: FloatArray | None = None
    ) -> LwrFunction:
        """Index the data (no work beyond the KD-tree and the prior: LWR is memory based)."""
        y = np.asarray(targets, dtype=np.float64)
        index = build_index(inputs, y.reshape(-1, 1), self.bandwidth, sample_weight)
        return LwrFunction(index, self.neighbours, self.ridge, self.weight_cutoff)
