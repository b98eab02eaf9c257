"""Kernel LWR, kernel mean and local max: the fit's defining properties and the guards' edges.

Written against the surviving mutants of ``make mutation`` on ``kernel_lwr.py`` (README,
Development): the ridge acts on the slopes only, sample weights act as repeated samples, a
given scale ``h`` is used, empty data and empty rows give 0 without warnings, the guards of
``kernel_mean`` and ``local_max`` at totals in (0, 1] and at the threshold, messages in full.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import sparse

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression.kernel_lwr import (
    gaussian_kernel_matrix,
    kernel_lwr,
    kernel_mean,
    local_max,
    lwr_data,
)

RNG = np.random.default_rng(4)
X = RNG.uniform(-1.0, 1.0, (30, 2))
XQ = RNG.uniform(-1.0, 1.0, (6, 2))
Y = (np.sin(3.0 * X[:, 0]) + X[:, 1] ** 2)[:, None]
W = gaussian_kernel_matrix(XQ, X, [3.0, 1.0])


def _weighted_ls(w: np.ndarray, u: np.ndarray, scale: np.ndarray, ridge: float) -> np.ndarray:
    """Per-query ``argmin sum_i w_i u_i (y_i - phi_i^T b)^2 + rho S |b_1:|^2`` at ``XQ``."""
    c = X.mean(axis=0)
    phi = np.hstack([np.ones((X.shape[0], 1)), (X - c) / scale])
    reg = np.diag([0.0, 1.0, 1.0])
    out = []
    for q in range(XQ.shape[0]):
        wq = w[q] * u
        a = phi.T @ (wq[:, None] * phi) + (ridge * wq.sum() + 1e-12) * reg
        beta = np.linalg.solve(a, phi.T @ (wq * Y[:, 0]))
        out.append(np.r_[1.0, (XQ[q] - c) / scale] @ beta)
    return np.array(out)


def test_the_ridge_shrinks_the_slopes_only() -> None:
    # rho -> large: the slopes vanish and the intercept is the local weighted mean
    # sum_i W_qi u_i y_i / S_q (a ridge on the intercept as well would pull it to 0); 1e-6
    u = RNG.uniform(0.2, 1.0, 30)
    fit = kernel_lwr(W, X, Y + 5.0, XQ, u, ridge=1e9)
    mean = (W @ (u * (Y[:, 0] + 5.0))) / (W @ u)
    np.testing.assert_allclose(fit.value[:, 0], mean, rtol=1e-6)


def test_sample_weights_act_as_repeated_samples() -> None:
    # u_i = 2 equals the sample i twice (its kernel column repeated), with the scale h fixed
    # (the inputs' standard deviation would change with the copies); round-off 1e-10
    u = np.ones(30)
    u[:10] = 2.0
    h = X.std(axis=0)
    fit = kernel_lwr(W, X, Y, XQ, u, scale=h, ridge=0.05)
    rep = sparse.hstack([W, W[:, :10]]).tocsr()
    twice = kernel_lwr(rep, np.vstack([X, X[:10]]), np.vstack([Y, Y[:10]]), XQ, scale=h,
                       ridge=0.05)
    np.testing.assert_allclose(fit.value, twice.value, atol=1e-10)
    np.testing.assert_allclose(fit.total, twice.total, atol=1e-12)


def test_a_given_scale_is_used() -> None:
    # the ridge acts on the slopes of (x - c) / h, so h changes the fit: our h against the
    # per-query least squares with that h (1e-10), and different from the default's fit
    u = RNG.uniform(0.2, 1.0, 30)
    h = np.array([0.1, 4.0])
    fit = kernel_lwr(W, X, Y, XQ, u, scale=h, ridge=0.5)
    np.testing.assert_allclose(fit.value[:, 0], _weighted_ls(W.toarray(), u, h, 0.5), atol=1e-10)
    default = kernel_lwr(W, X, Y, XQ, u, ridge=0.5)
    assert np.max(np.abs(fit.value - default.value)) > 1e-3


def test_features_center_scale_and_empty_data() -> None:
    # c = the data mean, h = the standard deviation, 1 for a constant input (exact); no data:
    # c = 0, h = 1, every query's value and total 0, and no numpy warning on the way
    x = np.column_stack([X[:, 0], np.full(30, 2.5)])
    data = lwr_data(x, Y)
    np.testing.assert_array_equal(data.center, x.mean(axis=0))
    np.testing.assert_array_equal(data.scale, [x[:, 0].std(), 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        empty = lwr_data(np.zeros((0, 2)), np.zeros((0, 1)))
        fit = kernel_lwr(sparse.csr_matrix((3, 0)), np.zeros((0, 2)), np.zeros((0, 1)),
                         XQ[:3])
    np.testing.assert_array_equal(empty.center, [0.0, 0.0])
    np.testing.assert_array_equal(empty.scale, [1.0, 1.0])
    np.testing.assert_array_equal(fit.value, np.zeros((3, 1)), strict=True)
    np.testing.assert_array_equal(fit.total, np.zeros(3), strict=True)


def test_kernel_mean_with_totals_below_one_and_zero() -> None:
    # no prior weight: a row of total 0.7 is the weighted mean of its values, a row of total 0
    # the prior p (not 0/0, and without a warning); exact to round-off 1e-12
    w = sparse.csr_matrix(np.array([[0.0, 0.7, 0.0], [0.0, 0.0, 0.0], [0.2, 0.3, 0.0]]))
    y = np.array([[1.0], [4.0], [9.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = kernel_mean(w, y, np.ones(3), np.array([-2.0]), 0.0)
    np.testing.assert_allclose(m[:, 0], [4.0, -2.0, (0.2 + 1.2) / 0.5], atol=1e-12)


def test_local_max_threshold_single_entries_and_empty() -> None:
    # entries strictly above the threshold count: row 0 has one at the threshold itself (value
    # 5, not counted) besides one above (value 3), neither the global max 7; row 1 has no
    # stored entry, row 2 one (value 5), row 3 one below the threshold; rows without a passing
    # entry take the global max; no values at all give 0 (exact)
    w = sparse.csr_matrix(np.array([[0.25, 0.0, 0.3], [0.0, 0.0, 0.0], [0.4, 0.0, 0.0],
                                    [0.1, 0.0, 0.0]]))
    np.testing.assert_array_equal(local_max(w, np.array([5.0, 7.0, 3.0]), 0.25),
                                  [3.0, 7.0, 5.0, 7.0])
    np.testing.assert_array_equal(local_max(sparse.csr_matrix((2, 0)), np.zeros(0), 0.1),
                                  np.zeros(2), strict=True)


def test_messages_name_the_argument_and_its_shape() -> None:
    with pytest.raises(ShapeError, match=r"^metric must have shape \(any,\), got shape \(1, 2\)$"):
        gaussian_kernel_matrix(XQ, X, [[3.0, 1.0]])
    with pytest.raises(ShapeError, match=r"^queries must have shape \(any, 2\)"
                                         r", got shape \(6, 3\)$"):
        gaussian_kernel_matrix(np.zeros((6, 3)), X, [3.0, 1.0])
    with pytest.raises(ShapeError, match=r"^inputs must have shape \(any, 2\)"
                                         r", got shape \(30, 1\)$"):
        gaussian_kernel_matrix(XQ, X[:, :1], [3.0, 1.0])
    for cutoff in (0.0, 1.0, 1.5):
        with pytest.raises(ConfigError, match=r"^need a metric > 0 and 0 < cutoff < 1, got"):
            gaussian_kernel_matrix(XQ, X, [3.0, 1.0], cutoff)
    with pytest.raises(ShapeError, match=r"^inputs must have shape \(any, any\)"
                                         r", got shape \(30,\)$"):
        kernel_lwr(W, X[:, 0], Y, XQ)
    with pytest.raises(ShapeError, match=r"^targets must have shape \(30, any\)"
                                         r", got shape \(29, 1\)$"):
        kernel_lwr(W, X, Y[:29], XQ)
    with pytest.raises(ShapeError, match=r"^sample_weight must have shape \(30,\)"
                                         r", got shape \(29,\)$"):
        kernel_lwr(W, X, Y, XQ, np.ones(29))
    with pytest.raises(ShapeError, match=r"^queries must have shape \(any, 2\)"
                                         r", got shape \(6, 1\)$"):
        kernel_lwr(W, X, Y, XQ[:, :1])
    with pytest.raises(ShapeError, match=r"^kernel weights must have shape \(6, 30\)"
                                         r", got shape \(2, 3\)$"):
        kernel_lwr(sparse.csr_matrix((2, 3)), X, Y, XQ)
