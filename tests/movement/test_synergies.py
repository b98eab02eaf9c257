"""Synchronous muscle synergies a = M c (ch. 5.1)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.movement.synergies.muscle import (
    fit_synergies,
    fit_synergies_nmf,
    fit_synergies_pca,
    match_synergies,
    synchronous_activation,
    synergy_coefficients,
    vaf,
)
from ocskills.movement.synergies.selection import choose_n_synergies, vaf_curve

D, K, N = 12, 4, 300


def _nonnegative_data(seed: int = 0) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Sparse non-negative synergies (D, K) and coefficients (K, N); A = M C exactly."""
    rng = np.random.default_rng(seed)
    M = rng.uniform(0.0, 1.0, (D, K))
    M[rng.uniform(size=(D, K)) < 0.4] = 0.0
    M /= np.linalg.norm(M, axis=0)
    C = rng.exponential(1.0, (K, N))
    C[rng.uniform(size=(K, N)) < 0.3] = 0.0
    return M, C, M @ C


def test_nmf_recovers_a_known_factorisation() -> None:
    M, C, A = _nonnegative_data()
    fit = fit_synergies_nmf(A, K, seed=0)
    assert fit.vaf > 0.999  # exact rank-4 non-negative data
    assert fit.M.shape == (D, K) and fit.C.shape == (K, N)
    assert np.all(fit.M >= 0.0) and np.all(fit.C >= 0.0)
    np.testing.assert_allclose(np.linalg.norm(fit.M, axis=0), 1.0, atol=1e-12)
    perm, similarity = match_synergies(M, fit.M)
    # up to permutation and (positive) scaling: cosine similarity of every pair > 0.999
    assert np.all(similarity > 0.999), similarity
    # both unit-norm, so the matched coefficients agree up to 1 % (relative Frobenius)
    err = np.linalg.norm(fit.C[perm] - C) / np.linalg.norm(C)
    assert err < 1e-2, err
    np.testing.assert_allclose(fit.activation(fit.C), fit.M @ fit.C)


def test_vaf_increases_with_the_number_of_synergies() -> None:
    _, _, A = _nonnegative_data(1)
    noisy = A + np.random.default_rng(2).uniform(0.0, 0.3, A.shape)
    curve = vaf_curve(noisy, 8, "nmf")
    assert curve.shape == (8,)
    # NMF is a local solver: allow 1e-3 of non-monotonicity, but the trend must be clear
    assert np.all(np.diff(curve) > -1e-3), curve
    assert curve[-1] - curve[0] > 0.05
    pca = vaf_curve(noisy, D, "pca")
    assert np.all(np.diff(pca) > -1e-12)  # the SVD truncation is exactly monotone
    assert pca[-1] == pytest.approx(1.0, abs=1e-12)  # K = D reproduces the data
    # the SVD is the rank-K least-squares optimum: never worse than NMF (tolerance 1e-9)
    assert np.all(pca[:8] >= curve - 1e-9)


def test_choose_n_synergies_finds_the_true_number() -> None:
    _, _, A = _nonnegative_data()
    assert choose_n_synergies(A, threshold=0.995) == K
    assert choose_n_synergies(A, threshold=0.995, method="pca") == K
    # the threshold rule alone: the smallest K reaching it, exactly at a point of the curve
    # (the SVD's curve is deterministic; a threshold off by 1e-3 picks another K)
    curve = vaf_curve(A, D, "pca")
    for k in (1, 2, 3):
        assert choose_n_synergies(A, float(curve[k - 1]), "pca", line_mse=None,
                                  centered=False) == k
        # just above the previous point (by 5e-4, well below the curve's steps): still k
        assert curve[k - 1] - curve[k - 2 if k > 1 else 0] > 1e-2 or k == 1
        if k > 1:
            assert choose_n_synergies(A, float(curve[k - 2]) + 5e-4, "pca", line_mse=None,
                                      centered=False) == k


def test_pca_synergies_of_signed_data() -> None:
    rng = np.random.default_rng(3)
    M = rng.normal(size=(D, 3))
    A = M @ rng.normal(size=(3, 200))
    fit = fit_synergies_pca(A, 3)
    assert fit.vaf == pytest.approx(1.0, abs=1e-12)  # exact rank-3 data
    # sign convention: each column's largest-magnitude entry is positive, so that the data and
    # their negation give the same synergies (and negated coefficients), to round-off 1e-12
    assert np.all(fit.M[np.argmax(np.abs(fit.M), axis=0), np.arange(3)] > 0.0)
    flipped = fit_synergies_pca(-A, 3)
    np.testing.assert_allclose(flipped.M, fit.M, atol=1e-12)
    np.testing.assert_allclose(flipped.C, -fit.C, atol=1e-10)
    np.testing.assert_allclose(fit.M.T @ fit.M, np.eye(3), atol=1e-12)  # orthonormal synergies
    # same column space as the true synergies: projection residual of M below 1e-10
    residual = M - fit.M @ (fit.M.T @ M)
    assert np.linalg.norm(residual) < 1e-10 * np.linalg.norm(M)
    # a fit with fewer synergies is the Eckart-Young optimum: 1 - VAF = sum of dropped s^2
    s = np.linalg.svd(A, compute_uv=False)
    fit2 = fit_synergies(A, 2, method="pca")
    assert 1.0 - fit2.vaf == pytest.approx(s[2] ** 2 / np.sum(s**2), rel=1e-9)


def test_coefficients_for_given_synergies() -> None:
    M, C, A = _nonnegative_data(4)
    np.testing.assert_allclose(synergy_coefficients(M, A), C, atol=1e-9)  # NNLS, exact data
    signed = M @ np.random.default_rng(5).normal(size=(K, 50))
    c = synergy_coefficients(M, signed, nonnegative=False)
    np.testing.assert_allclose(M @ c, signed, atol=1e-10)  # least squares, exact data
    # data outside the cone of M: the constrained optimum differs from clipped least squares,
    # checked against an independent bounded least-squares solver (scipy's lsq_linear)
    from scipy.optimize import lsq_linear

    rng = np.random.default_rng(6)
    outside = np.abs(rng.normal(size=(M.shape[0], 20)))
    c_nn = synergy_coefficients(M, outside)
    ref = np.stack([lsq_linear(M, outside[:, j], bounds=(0.0, np.inf), tol=1e-12).x
                    for j in range(20)], axis=1)
    np.testing.assert_allclose(c_nn, ref, atol=1e-8)  # two solvers of one convex problem
    clipped = np.clip(np.linalg.lstsq(M, outside, rcond=None)[0], 0.0, None)
    assert np.any(c_nn == 0.0) and np.max(np.abs(clipped - c_nn)) > 1e-3


def test_synthesize_and_vaf() -> None:
    M, C, A = _nonnegative_data()
    np.testing.assert_allclose(synchronous_activation(M, C), A, atol=0)
    np.testing.assert_allclose(synchronous_activation(M, C[:, 0]), A[:, 0], atol=0)
    assert vaf(A, A) == 1.0
    assert vaf(A, np.zeros_like(A)) == 0.0
    assert vaf(A, 0.5 * A) == pytest.approx(0.75, abs=1e-14)


def test_bad_inputs_raise_package_errors() -> None:
    _, _, A = _nonnegative_data()
    signed = A - A.mean()
    with pytest.raises(BoundsError, match="non-negative"):
        fit_synergies_nmf(signed, 2)
    with pytest.raises(BoundsError,
                       match=r"non-negative synergies need non-negative data \(muscle"):
        vaf_curve(signed, 3, "nmf")
    with pytest.raises(BoundsError,
                       match=r"non-negative synergies need non-negative data \(muscle"):
        synergy_coefficients(np.ones((D, 2)), signed)
    with pytest.raises(ConfigError, match="n_synergies"):
        fit_synergies_nmf(A, 0)
    with pytest.raises(ConfigError, match="n_synergies"):
        fit_synergies_pca(A, D + 1)
    with pytest.raises(ConfigError, match="method"):
        fit_synergies(A, 2, method="ica")  # type: ignore[arg-type]
    with pytest.raises(ConfigError,
                       match=r"NMF needs data with at least one positive entry; A is all zero"):
        fit_synergies_nmf(np.zeros((3, 4)), 1)
    with pytest.raises(ConfigError, match=r"the VAF is undefined for all-zero data A"):
        vaf(np.zeros((3, 4)), np.zeros((3, 4)))
    with pytest.raises(ConfigError, match="threshold"):
        choose_n_synergies(A, threshold=1.5)
    bad = A.copy()
    bad[0, 0] = np.nan
    with pytest.raises(NonFiniteError,
                       match=r"A must be finite \(no NaN or inf\), found non-finite entries at"):
        fit_synergies_nmf(bad, 2)
    with pytest.raises(ShapeError, match=r"A must have shape \(any, any\), got shape \(300,\)"):
        fit_synergies_pca(A[0], 1)
    with pytest.raises(ShapeError, match=r"c must have shape \(3,\), got shape \(4,\)"):
        synchronous_activation(np.ones((D, 3)), np.ones(4))
    with pytest.raises(ShapeError, match=r"A must have shape \(13, any\), got shape \(12, 300\)"):
        synergy_coefficients(np.ones((D + 1, 2)), A)
    with pytest.raises(ShapeError,
                       match=r"A_hat must have shape \(12, 300\), got shape \(12, 299\)"):
        vaf(A, A[:, :-1])
    with pytest.raises(ConfigError, match=r"synergies to match must be non-zero columns"):
        match_synergies(np.zeros((D, 2)), np.ones((D, 2)))


def test_muscle_validation_edge_cases_and_normalization() -> None:
    """Boundaries, names in messages, the zero-column normalization and the similarity scale.

    Kills the mutants of ``make mutation`` in ``muscle.py`` listed as such in the README's
    "Development" section (seed 0 data, exact comparisons or 1e-12).
    """
    from ocskills.movement.synergies.muscle import NMFOptions, _normalize

    M, C, A = _nonnegative_data()
    # the normalization: unit columns, a zero column kept with its coefficients unscaled
    Mz = np.array([[0.0, 0.3, 3.0], [0.0, 0.4, 4.0]])
    Cz = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    Mn, Cn = _normalize(Mz, Cz)
    np.testing.assert_allclose(Mn, [[0.0, 0.6, 0.6], [0.0, 0.8, 0.8]], rtol=1e-15)
    np.testing.assert_allclose(Cn, [[1.0, 2.0], [1.5, 2.0], [25.0, 30.0]], rtol=1e-15)
    # valid boundaries: stall_iter = 1, data below 1 (exact rank 4: fitted exactly)
    NMFOptions(stall_iter=1, stall_tol=0.0)
    assert fit_synergies_nmf(A / (2.0 * A.max()), K).vaf > 0.999
    # the solver met its tolerance: converged without the stall check (which would say no)
    loose = fit_synergies_nmf(A, K, tol=0.5)
    assert loose.converged and loose.n_iter < 2000
    # at the iteration cap, continuing from the returned factors still raises the VAF (3.5e-6
    # over 20 iterations); a restart from NNDSVDA or a single iteration would not show it
    from test_synergy_selection import _synergy_data

    floor = _synergy_data(3, 0, n=500)
    capped = fit_synergies_nmf(floor, 5, max_iter=50)
    assert capped.n_iter == 50 and not capped.converged
    assert fit_synergies(floor, 5).n_iter == 2000  # the dispatcher's default cap
    # the seed only reaches NNDSVDA's randomized SVD, exact to round-off on 8 x 500 data (the
    # fits differ by 1.5e-15): why the seed mutants survive (README "Development")
    np.testing.assert_allclose(fit_synergies(floor, 3, seed=1).M, fit_synergies(floor, 3).M,
                               rtol=0.0, atol=1e-12)
    # similarity is the cosine of the matched columns, whatever their norms
    perm, sim = match_synergies(3.0 * M, 0.5 * M[:, [2, 0, 3, 1]])
    np.testing.assert_array_equal(perm, [1, 3, 0, 2])
    np.testing.assert_allclose(sim, 1.0, rtol=1e-12)
    # invalid input, each with its own message
    with pytest.raises(ConfigError, match=r"NMFOptions.stall_tol must be a finite number in \[0"):
        NMFOptions(stall_tol=-1.0)
    for k in (2.0, True):
        with pytest.raises(ConfigError, match=r"n_synergies must be an integer in 1\.\.12"):
            fit_synergies_pca(A, k)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"NMFOptions.tol must be a finite number in \[0"):
        fit_synergies(A, 2, method="pca", tol=-1.0)
    with pytest.raises(ConfigError, match=r"^NMF needs data with at least one positive entry"):
        fit_synergies_nmf(np.zeros((3, 4)), 1)
    with pytest.raises(ShapeError, match=r"^M must have shape \(any, any\), got shape \(12,\)"):
        synchronous_activation(M[:, 0], C)
    with pytest.raises(ShapeError, match=r"^c must have shape \(4, any\), got shape \(5, 3\)"):
        synchronous_activation(M, np.ones((5, 3)))
    with pytest.raises(NonFiniteError, match=r"^c must be finite"):
        synchronous_activation(M, [1.0, np.nan, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"^A must have shape \(any, any\), got shape \(300,\)"):
        vaf(A[0], A[0])
    with pytest.raises(ShapeError, match=r"^M must have shape \(any, any\), got shape \(12,\)"):
        synergy_coefficients(M[:, 0], A)
    with pytest.raises(ShapeError, match=r"^M_ref must have shape \(any, any\), got shape \(12,"):
        match_synergies(M[:, 0], M)
    with pytest.raises(ShapeError, match=r"^M_est must have shape \(12, 4\), got shape \(12, 3\)"):
        match_synergies(M, M[:, :3])
    with pytest.raises(ConfigError, match=r"^synergies to match must be non-zero columns$"):
        match_synergies(np.ones((D, 2)), np.zeros((D, 2)))
    # data checks: one muscle or one sample is data, none is not; the first negative entry named
    assert fit_synergies_pca(A[:1], 1).vaf == pytest.approx(1.0, abs=1e-12)
    assert fit_synergies_pca(A[:, :1], 1).vaf == pytest.approx(1.0, abs=1e-12)
    for empty in (A[:0], A[:, :0]):
        with pytest.raises(ShapeError, match=r"^A must have shape \(any, any\), got shape \("):
            fit_synergies_pca(empty, 1)
    signed = np.ones((3, 4))
    signed.flat[2], signed.flat[5], signed.flat[7] = 0.0, -1.0, -2.0
    with pytest.raises(BoundsError, match=r"A has a negative entry -1 at flat index 5; use"):
        fit_synergies_nmf(signed, 1)
    rows = np.repeat([[0.1], [0.2]], 5, axis=1)  # each row constant, the rows differ
    with pytest.raises(ConfigError, match=r"^the centered VAF \(R\^2\) is undefined for data "
                                          r"that is constant in every muscle \(row of A\)$"):
        vaf(rows, np.zeros((2, 5)), centered=True)
    with pytest.raises(ConfigError, match=r"^the VAF is undefined for all-zero data A$"):
        vaf(np.zeros((2, 3)), np.zeros((2, 3)))
