"""Global affine least-squares fit ``y = c + J z``: the prior and fallback of the LWR fits."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray


class LinearModel(NamedTuple):
    """Affine model ``y = offset + jacobian @ z``.

    Attributes
    ----------
    offset : ndarray, shape (m,)
    jacobian : ndarray, shape (m, d)
    """

    offset: FloatArray
    jacobian: FloatArray

    def __call__(self, z: FloatArray) -> FloatArray:
        """Evaluate at ``z`` of shape (Q, d); returns (Q, m)."""
        return self.offset + z @ self.jacobian.T


def _varies(inputs: FloatArray, scale: FloatArray) -> FloatArray:
    """Per column of (N, d) inputs, ``True`` if the input varies; (d,) bool.

    Not all its values are equal, and its spread ``scale`` (d,) is positive (the standard
    deviation underflows to 0 for spreads below ~1e-154: such a column counts as constant).
    """
    return np.asarray((np.ptp(inputs, axis=0) > 0) & (scale > 0))


def global_linear_fit(
    inputs: FloatArray, targets: FloatArray, weights: FloatArray | None = None
) -> LinearModel:
    """Least-squares affine fit ``y = c + J z`` of all data (the LWR prior and fallback).

    Solved through the ``d x d`` normal equations of the centered and standardised inputs, with
    the minimum-norm (pseudo-inverse) solution where the data are rank deficient: a single
    sample, or an input that never varies (among the samples of positive weight), gets slope 0
    in that direction. Such an input is detected exactly (all its values equal) and its
    centered column set to 0: its computed mean differs from the constant by round-off, and
    standardizing that round-off gave it a full-size spurious slope before (e.g. 1.45 for a
    column of 0.1's).

    Parameters
    ----------
    inputs : ndarray, shape (N, d)
    targets : ndarray, shape (N, m)
    weights : ndarray, shape (N,), optional
        Per-sample weights ``u_i >= 0`` with a positive sum (weighted least squares).

    Raises
    ------
    ConfigError
        No samples, or weights negative or summing to 0.
    """
    if inputs.shape[0] == 0:
        raise ConfigError("global_linear_fit needs at least one sample")
    if weights is not None:
        if np.any(weights < 0) or not np.sum(weights) > 0:
            raise ConfigError("global_linear_fit's weights must be >= 0 with a positive sum")
        p = weights / np.sum(weights)
        mean_zw, mean_yw = p @ inputs, p @ targets
        scale_w = np.sqrt(p @ (inputs - mean_zw) ** 2)
        varies_w = _varies(inputs[p > 0], scale_w)
        scale_w = np.where(varies_w, scale_w, 1.0)
        zw = np.where(varies_w, (inputs - mean_zw) / scale_w, 0.0)
        coef_w, *_ = np.linalg.lstsq(
            zw.T @ (p[:, None] * zw), zw.T @ (p[:, None] * (targets - mean_yw)), rcond=1e-12
        )
        jac_w = (coef_w / scale_w[:, None]).T
        return LinearModel(offset=mean_yw - jac_w @ mean_zw, jacobian=jac_w)
    mean_z, mean_y = inputs.mean(axis=0), targets.mean(axis=0)
    scale = inputs.std(axis=0)
    varies = _varies(inputs, scale)
    scale = np.where(varies, scale, 1.0)
    zs = np.where(varies, (inputs - mean_z) / scale, 0.0)
    coef, *_ = np.linalg.lstsq(zs.T @ zs, zs.T @ (targets - mean_y), rcond=1e-12)
    jac = (coef / scale[:, None]).T
    return LinearModel(offset=mean_y - jac @ mean_z, jacobian=jac)
