"""LWR, its smoother and its refit against an independent reference (mutation-testing survivors).

The reference solves each query's ridge-to-prior weighted least squares of the module docstring
of :mod:`ocskills.learn.regression.lwr` (Atkeson, Moore & Schaal 1997; LAWER's weighted fit,
eq. (4.16) of the thesis) as one stacked ``numpy.linalg.lstsq`` problem, picks the neighbour sets
by brute force (sorted distances, cut-off radius ``sqrt(-2 ln w_min)``) and fits the prior with
its own weighted affine least squares: nothing of the library but the function under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.learn.regression.lwr import (
    DEFAULT_RIDGE,
    DEFAULT_WEIGHT_CUTOFF,
    build_index,
    default_neighbours,
    local_linear_fit,
    lwr_predict,
    neighbour_weights,
    solve_local_fits,
    with_targets,
)
from ocskills.learn.regression.lwr_smoother import build_design, build_smoother, refit, smooth

# round-off of O(1) predictions from well-conditioned 3 x 3 / 4 x 4 systems, solved two ways
TOL = 1e-9


def _prior(z: np.ndarray, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted affine least squares ``y ~ c + J z``: offset (m,), Jacobian (m, d)."""
    A = np.hstack([np.ones((z.shape[0], 1)), z]) * np.sqrt(u)[:, None]
    coef = np.linalg.lstsq(A, y * np.sqrt(u)[:, None], rcond=None)[0]
    return coef[0], coef[1:].T


def _reference(z, y, h, u, q, k, w_min, ridge):  # type: ignore[no-untyped-def]
    """Brute-force LWR at queries q: value (Q, m), Jacobian (Q, m, d), weight sum (Q,)."""
    u = np.ones(z.shape[0]) if u is None else u
    c_g, J_g = _prior(z, y, u)
    r_c = np.sqrt(-2.0 * np.log(w_min))
    d, m = z.shape[1], y.shape[1]
    values, jacs, sums = [], [], []
    for qi in q:
        dist = np.linalg.norm((z - qi) / h, axis=1)
        order = np.argsort(dist)
        near = order[: min(k, z.shape[0])]
        near = near[dist[near] < r_c]
        w = np.exp(-0.5 * dist[near] ** 2) * u[near]
        X = np.hstack([np.ones((near.size, 1)), (z[near] - qi) / h])
        A = np.vstack([X * np.sqrt(w)[:, None], np.sqrt(ridge) * np.eye(d + 1)])
        prior = np.vstack([(c_g + J_g @ qi)[None, :], (J_g * h).T])  # [y_g(q); S_g^T]
        B = np.vstack([y[near] * np.sqrt(w)[:, None], np.sqrt(ridge) * prior])
        coef = np.linalg.lstsq(A, B, rcond=None)[0]  # (d + 1, m)
        values.append(coef[0])
        jacs.append(coef[1:].T / h)
        sums.append(w.sum())
    return np.array(values), np.array(jacs).reshape(-1, m, d), np.array(sums)


def _data(seed: int, n: int = 120, d: int = 2, m: int = 2):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    z = rng.uniform(-1, 1, (n, d))
    y = np.column_stack([np.sin(3 * z[:, 0]) + z[:, -1] ** 2, np.cos(2 * z.sum(axis=1))])[:, :m]
    q = np.vstack([rng.uniform(-1.1, 1.1, (15, d)), np.full((1, d), 2.2)])  # one far query
    return z, y, q, rng.uniform(0.2, 3.0, n)


@pytest.mark.parametrize("weighted", [False, True])
def test_lwr_predict_equals_brute_force_weighted_least_squares(weighted: bool) -> None:
    """Seed 3; k = 12 and w_min = 0.05 both cut (a few points lie within r_c = 2.45 h)."""
    z, y, q, u = _data(3)
    u = u if weighted else None
    h = np.array([0.3, 0.5])
    index = build_index(z, y, h, u)
    got = lwr_predict(index, q, k=12, weight_cutoff=0.05, ridge=0.02)
    value, jac, sums = _reference(z, y, h, u, q, 12, 0.05, 0.02)
    np.testing.assert_allclose(got.value, value, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.jacobian, jac, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.weight_sum, sums, rtol=0, atol=1e-12)
    assert sums[-1] < 0.05 and sums[:-1].max() > 1.0  # a sparse and some supported queries


def test_lwr_predict_defaults_are_documented_values() -> None:
    """k = max(50, 5 (d + 1)) = 50, w_min = 1e-6, lambda = 1e-3 (module docstring); seed 5."""
    assert (DEFAULT_RIDGE, DEFAULT_WEIGHT_CUTOFF) == (1e-3, 1e-6)
    assert [default_neighbours(d) for d in (1, 9, 10, 12)] == [50, 50, 55, 65]
    z, y, q, _ = _data(5, n=150, d=1)
    h = np.array([0.6])  # wide: more than 50 points within the cut-off, so k = 50 truncates
    got = lwr_predict(build_index(z, y, h), q)
    value, jac, _ = _reference(z, y, h, None, q, 50, 1e-6, 1e-3)
    np.testing.assert_allclose(got.value, value, rtol=0, atol=TOL)
    np.testing.assert_allclose(got.jacobian, jac, rtol=0, atol=TOL)
    other = _reference(z, y, h, None, q, 51, 1e-6, 1e-3)[0]
    assert np.abs(other - value).max() > 1e-6  # k matters on these data


def test_neighbour_weights_pads_missing_points_with_index_n() -> None:
    """Points beyond r_c or k are index N with weight 0; the rest are sorted by distance."""
    z = np.array([[0.0], [1.0], [3.0], [10.0]])
    index = build_index(z, z, 1.0)
    r29 = np.exp(-0.5 * 2.9**2)  # r_c = 2.9
    idx, w = neighbour_weights(index, np.array([[0.2]]), k=3, weight_cutoff=r29)
    np.testing.assert_array_equal(idx, [[0, 1, 2]])
    np.testing.assert_allclose(w, np.exp(-0.5 * np.array([[0.2, 0.8, 2.8]]) ** 2), rtol=1e-14)
    idx, w = neighbour_weights(index, np.array([[0.2]]), k=3, weight_cutoff=np.exp(-0.5))
    np.testing.assert_array_equal(idx, [[0, 1, 4]])
    np.testing.assert_allclose(w, [[np.exp(-0.02), np.exp(-0.32), 0.0]], rtol=1e-14)
    idx, w = neighbour_weights(index, np.array([[0.9]]), k=1)  # k = 1 is valid
    np.testing.assert_array_equal(idx, [[1]])
    np.testing.assert_allclose(w, [[np.exp(-0.005)]], rtol=1e-14)
    idx, _ = neighbour_weights(index, np.array([[0.2]]), k=9, weight_cutoff=1e-30)  # k -> N = 4
    np.testing.assert_array_equal(idx, [[0, 1, 2, 3]])
    assert idx.dtype == np.int64 and index.n_samples == 4


@pytest.mark.parametrize("weighted", [False, True])
def test_smoother_and_refit_equal_brute_force(weighted: bool) -> None:
    """build_smoother/smooth and build_design/refit (numpy and compiled) against the reference."""
    z, y, q, u = _data(8)
    h = np.array([0.4, 0.3])
    w_min, k, ridge = 0.02, 15, 0.05
    index = build_index(z, np.zeros_like(y), h, u if weighted else None)
    idx, w = neighbour_weights(index, q / h, k=k, weight_cutoff=w_min)
    sm = build_smoother(index, z, q, idx, w, ridge)
    design = build_design(index, z, q, idx, w)
    uu = u if weighted else np.ones(z.shape[0])
    for j in range(2):
        ref = _reference(z, y[:, j : j + 1], h, uu, q, k, w_min, ridge)[0][:, 0]
        np.testing.assert_allclose(smooth(sm, y[:, j]), ref, rtol=0, atol=TOL)
        np.testing.assert_allclose(smooth(sm, y[:, j], compiled=True), ref, rtol=0, atol=TOL)
        for compiled in (False, True):
            got = refit(design, y[:, j], uu, ridge, compiled=compiled)
            np.testing.assert_allclose(got, ref, rtol=0, atol=TOL)
        # the default is the compiled kernel, bit for bit
        np.testing.assert_array_equal(refit(design, y[:, j], uu, ridge),
                                      refit(design, y[:, j], uu, ridge, compiled=True))
        assert not np.array_equal(refit(design, y[:, j], uu, ridge, compiled=False),
                                  refit(design, y[:, j], uu, ridge, compiled=True))


def test_with_targets_equals_a_new_index() -> None:
    """Same inputs, new targets and weights: the predictions of a freshly built index; seed 4."""
    z, y, q, u = _data(4)
    h = np.array([0.3, 0.5])
    old = build_index(z, np.zeros_like(y), h, u)
    small = u * 1e-3  # a zero weight and a sum below 1 are valid
    small[0] = 0.0
    for uu in (None, u[::-1].copy(), small):
        new = with_targets(old, z, y, uu)
        fresh = build_index(z, y, h, uu)  # the same fields, padding rows included
        np.testing.assert_array_equal(new.targets, fresh.targets)
        np.testing.assert_allclose(new.prior.offset, fresh.prior.offset, rtol=0, atol=1e-12)
        if uu is not None:
            np.testing.assert_array_equal(new.sample_weights, fresh.sample_weights)
        got = lwr_predict(new, q, k=20, weight_cutoff=0.01, ridge=0.01)
        value, jac, _ = _reference(z, y, h, uu, q, 20, 0.01, 0.01)
        np.testing.assert_allclose(got.value, value, rtol=0, atol=TOL)
        np.testing.assert_allclose(got.jacobian, jac, rtol=0, atol=TOL)
        assert (new.sample_weights is None) == (uu is None)


def test_local_linear_fit_closed_form_single_point() -> None:
    """One point at the query, weight w, d = 1: b = (w y + lambda y_g) / (w + lambda), S = S_g."""
    b, s = local_linear_fit(np.array([[0.5]]), np.array([[[0.5]]]), np.array([[[2.0]]]),
                            np.array([[3.0]]), np.array([[1.0]]), np.array([[0.7]]), ridge=0.5)
    np.testing.assert_allclose(b, [[(3.0 * 2.0 + 0.5 * 1.0) / 3.5]], rtol=1e-14)
    np.testing.assert_allclose(s, [[[0.7]]], rtol=1e-14)


def test_errors_name_the_bad_argument() -> None:
    """Every message in full."""
    z = np.array([[0.0], [1.0], [2.0]])
    index = build_index(z, z, 1.0)
    idx, w = neighbour_weights(index, z, k=2)
    no_data = r"^LWR needs at least one data point; add samples first$"
    with pytest.raises(ConfigError, match=no_data):
        build_index(np.zeros((0, 1)), np.zeros((0, 1)), 1.0)
    bad_u = r"^sample_weights must be >= 0 with a positive sum$"
    for u in ([1.0, -1.0, 1.0], [0.0, 0.0, 0.0]):
        with pytest.raises(ConfigError, match=bad_u):
            build_index(z, z, 1.0, u)
        with pytest.raises(ConfigError, match=bad_u):
            with_targets(index, z, z, u)
        with pytest.raises(ConfigError, match=bad_u):
            refit(build_design(index, z, z, idx, w), z[:, 0], np.array(u), 1e-3)
    # a zero weight and a sum below 1 are valid: noise-free linear data are reproduced exactly
    design = build_design(index, z, z, idx, w)
    for compiled in (False, True):
        got = refit(design, z[:, 0], np.array([0.0, 0.1, 0.1]), 1e-3, compiled=compiled)
        np.testing.assert_allclose(got, z[:, 0], rtol=0, atol=1e-12)
    with pytest.raises(ConfigError, match=r"^number of neighbours k must be >= 1, got 0$"):
        neighbour_weights(index, z, k=0)
    for ridge in (0.0, -1.0, np.inf):
        msg = rf"^ridge must be a positive finite number, got {ridge}$"
        with pytest.raises(ConfigError, match=msg):
            solve_local_fits(np.ones((1, 1, 2)), np.ones((1, 1, 1)), np.ones((1, 1)),
                             np.ones((1, 1)), np.ones((1, 1)), ridge)
        with pytest.raises(ConfigError, match=msg):
            build_smoother(index, z, z, idx, w, ridge)
        with pytest.raises(ConfigError, match=msg):
            refit(build_design(index, z, z, idx, w), z[:, 0], np.ones(3), ridge)
    # finite data whose sums overflow (two targets of 1e308 at nearby inputs)
    z2, y2 = np.array([[0.0], [0.1]]), np.full((2, 1), 1e308)
    non_finite = r"^LWR produced non-finite predictions; check the data scale and ridge$"
    with np.errstate(over="ignore", invalid="ignore"):
        index2 = build_index(z2, y2, 1.0)
        idx2, w2 = neighbour_weights(index2, z2)
        with pytest.raises(SolverError, match=non_finite):
            lwr_predict(index2, z2)
        # a finite value with an infinite Jacobian: a local slope of 1e4 per bandwidth 1e-305
        h3 = 1e-305
        z3 = np.array([[0.0], [1.0], [100.0], [101.0]]) * h3
        with pytest.raises(SolverError, match=non_finite):
            lwr_predict(build_index(z3, np.array([[0.0], [1e4], [0.0], [0.0]]), h3),
                        np.array([[0.5 * h3]]))
        for compiled in (False, True):
            with pytest.raises(SolverError, match=non_finite):
                refit(build_design(index2, z2, z2, idx2, w2), y2[:, 0], np.ones(2), 1e-3,
                      compiled=compiled)


def test_singular_normal_equations_raise_solver_error() -> None:
    """Sample weights 1e20 on 3 equal inputs one bandwidth off the query: G = W [[1, 1], [1, 1]]
    and ``+ 1e-3 I`` is lost to round-off, so G is exactly singular (numpy raises LinAlgError;
    the compiled kernel's second Cholesky pivot is 0 and it raised nothing before session 10)."""
    z, y = np.ones((3, 1)), np.zeros((3, 1))
    index = build_index(z, y, 1.0, np.full(3, 1e20))
    q = np.zeros((1, 1))
    idx, w = neighbour_weights(index, q)
    msg = r"^LWR normal equations could not be solved$"
    with pytest.raises(SolverError, match=msg):
        build_smoother(index, z, q, idx, w, 1e-3)
    with pytest.raises(SolverError, match=msg):
        lwr_predict(index, q)
    for compiled in (False, True):  # the numba kernel's Cholesky pivot is exactly 0 here
        with pytest.raises(SolverError, match=msg):
            refit(build_design(index, z, q, idx, w), y[:, 0], np.full(3, 1e20), 1e-3,
                  compiled=compiled)


def test_smooth_defaults_to_numpy_and_checks_targets() -> None:
    """``compiled=False`` by default (bit for bit; the kernel differs by round-off); seed 8."""
    z, _, q, _ = _data(8)
    h = np.array([0.4, 0.3])
    index = build_index(z, np.zeros((z.shape[0], 1)), h)
    idx, w = neighbour_weights(index, q / h, k=15)
    sm = build_smoother(index, z, q, idx, w, 0.05)
    y = np.random.default_rng(8).standard_normal(z.shape[0])
    np.testing.assert_array_equal(smooth(sm, y), smooth(sm, y, compiled=False))
    assert np.abs(smooth(sm, y, compiled=True) - smooth(sm, y)).max() < 1e-12
    for bad in (np.zeros(119), np.zeros((120, 1))):
        with pytest.raises(ShapeError, match=rf"^targets must have shape \(120,\), got shape "
                           rf"\({bad.shape[0]},{' 1' if bad.ndim == 2 else ''}\)$"):
            smooth(sm, bad)


def test_shapes_are_checked_with_the_argument_named() -> None:
    """ShapeError messages of lwr_predict's query and with_targets' targets and weights."""
    z = np.random.default_rng(2).uniform(-1, 1, (6, 2))
    index = build_index(z, z, 0.5)
    query_shape = r"^query must have shape \(any, 2\), got shape "
    with pytest.raises(ShapeError, match=query_shape + r"\(4, 3\)$"):
        lwr_predict(index, np.zeros((4, 3)))
    with pytest.raises(ShapeError, match=query_shape + r"\(2,\)$"):
        lwr_predict(index, np.zeros(2))
    y_shape = r"^targets must have shape \(6, any\), got shape \(5, 2\)$"
    with pytest.raises(ShapeError, match=y_shape):
        with_targets(index, z, np.zeros((5, 2)))
    u_shape = r"^sample_weights must have shape \(6,\), got shape \(5,\)$"
    with pytest.raises(ShapeError, match=u_shape):
        with_targets(index, z, z, np.ones(5))
    design = build_design(index, z, z, *neighbour_weights(index, z / 0.5, k=3))
    with pytest.raises(ShapeError, match=u_shape):
        refit(design, np.zeros(6), np.ones(5), 1e-3)
    with pytest.raises(ShapeError, match=r"^targets must have shape \(6,\), got shape \(6, 1\)$"):
        refit(design, np.zeros((6, 1)), np.ones(6), 1e-3)
    z_shape = r"^inputs must have shape \(any, any\), got shape \(6,\)$"
    with pytest.raises(ShapeError, match=z_shape):
        build_index(np.zeros(6), z, 0.5)
    with pytest.raises(ShapeError, match=r"^targets must have shape \(6, any\), got shape \(6,\)$"):
        build_index(z, np.zeros(6), 0.5)
    with pytest.raises(ShapeError, match=u_shape):
        build_index(z, z, 0.5, np.ones(5))
