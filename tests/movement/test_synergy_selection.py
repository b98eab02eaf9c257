"""The number of synchronous synergies from the VAF curve, and the NMF solver settings."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.movement.synergies.muscle import fit_synergies, fit_synergies_nmf, vaf
from ocskills.movement.synergies.selection import choose_n_synergies, tail_line_mse, vaf_curve


def _synergy_data(k: int, seed: int, d: int = 8, n: int = 200, noise: float = 0.02) -> FloatArray:
    """``d`` muscles from ``k`` sparse non-negative synergies plus Gaussian noise of
    ``noise`` times the data's RMS, clipped at 0: (d, n)."""
    rng = np.random.default_rng(seed)
    M = rng.uniform(0.0, 1.0, (d, k))
    M[rng.uniform(size=(d, k)) < 0.3] = 0.0
    M += 1e-3
    M /= np.linalg.norm(M, axis=0)
    C = rng.exponential(1.0, (k, n))
    C[rng.uniform(size=(k, n)) < 0.3] = 0.0
    A = M @ C
    return np.clip(A + noise * np.sqrt(np.mean(A**2)) * rng.normal(size=A.shape), 0.0, None)


def test_the_default_criterion_finds_the_known_number_of_synergies() -> None:
    # 8 muscles, K = 1..4 known synergies, 2 % noise, seeds 100..102: 12 of 12 correct (a wider
    # sweep, K = 1..5, noise 2/5/10 %, 8 seeds: 118 of 120, see the README's synergies section)
    chosen = {(k, s): choose_n_synergies(_synergy_data(k, s), max_iter=500)
              for k in (1, 2, 3, 4) for s in (100, 101, 102)}
    assert all(v == k for (k, _), v in chosen.items()), chosen


def test_the_uncentered_threshold_alone_picks_too_few_synergies() -> None:
    # the defect the default avoids: uncentered VAF passes 0.9 below K = 3 on 3-synergy data
    A = _synergy_data(3, 0)
    assert choose_n_synergies(A, centered=False, line_mse=None, max_iter=500) < 3
    assert choose_n_synergies(A, max_iter=500) == 3


def test_tail_line_mse_by_hand() -> None:
    # tail [0, 0, 1] at j = 0, 1, 2: line 1/3 + (j - 1)/2, residuals -1/6, 1/3, -1/6 -> 1/18
    np.testing.assert_allclose(tail_line_mse([0.0, 0.0, 1.0]), [1.0 / 18.0, 0.0, 0.0],
                               atol=1e-15)
    # a straight curve has straight tails; tails of 1-2 points are 0 (tolerance: round-off)
    np.testing.assert_allclose(tail_line_mse(0.3 + 0.1 * np.arange(6)), 0.0, atol=1e-30)
    # the tail from k = 1 of [0, 0, 0, 1] is the hand case again
    assert tail_line_mse([0.0, 0.0, 0.0, 1.0])[1] == pytest.approx(1.0 / 18.0, rel=1e-12)


def test_centered_vaf_and_tiny_data() -> None:
    rng = np.random.default_rng(0)
    A = rng.uniform(1.0, 2.0, (4, 30))
    mean = np.repeat(A.mean(axis=1, keepdims=True), 30, axis=1)
    assert vaf(A, mean, centered=True) == pytest.approx(0.0, abs=1e-12)  # the mean: R^2 = 0
    assert vaf(A, mean) > 0.9  # while the uncentered VAF credits the mean
    half = 0.5 * (A + mean)  # residual = half the deviation: R^2 = 1 - 1/4
    assert vaf(A, half, centered=True) == pytest.approx(0.75, abs=1e-12)
    # data around 1e-200 (their squares underflow): the same VAF as the data scaled to 1
    tiny = 1e-200 * A
    assert vaf(tiny, 1e-200 * half, centered=True) == pytest.approx(0.75, abs=1e-12)
    assert vaf(tiny, 0.5 * tiny) == pytest.approx(0.75, abs=1e-12)
    with pytest.raises(ConfigError, match=r"undefined for data that is constant in every muscle"):
        vaf(np.full((3, 5), 0.1), np.zeros((3, 5)), centered=True)


def test_nmf_converged_at_the_noise_floor_despite_the_iteration_cap() -> None:
    A = _synergy_data(3, 0, n=500)
    fit = fit_synergies_nmf(A, 5)  # 5 synergies for 3: the extra two fit noise, slowly
    assert fit.n_iter == 2000  # scikit-learn stopped at its cap ...
    assert fit.converged  # ... but further iterations do not raise the VAF (by > 1e-6)
    early = fit_synergies_nmf(A, 5, max_iter=5)
    assert early.n_iter == 5 and not early.converged
    assert fit_synergies_nmf(A, 3).converged and fit_synergies_nmf(A, 3).n_iter < 2000


def test_solver_settings_pass_through() -> None:
    A = _synergy_data(3, 1)
    assert fit_synergies(A, 3, max_iter=3).n_iter == 3
    short = vaf_curve(A, 3, max_iter=1)
    full = vaf_curve(A, 3)
    assert full[2] - short[2] > 1e-4, (short, full)  # one iteration is far from the optimum
    assert vaf_curve(A, 3, centered=True)[0] < full[0] - 0.1  # R^2 below the uncentered VAF
    for call in (lambda: fit_synergies_nmf(A, 2, max_iter=0),
                 lambda: fit_synergies(A, 2, max_iter=0),
                 lambda: fit_synergies(A, 2, method="pca", max_iter=0),
                 lambda: vaf_curve(A, 2, max_iter=0),
                 lambda: choose_n_synergies(A, max_iter=0)):
        with pytest.raises(ConfigError, match=r"NMFOptions.max_iter must be an integer >= 1, "
                                              r"got 0"):
            call()
    with pytest.raises(ConfigError, match=r"NMFOptions.tol must be a finite number in \[0, inf"):
        fit_synergies_nmf(A, 2, tol=-1.0)
    with pytest.raises(ConfigError, match=r"NMFOptions.tol must be a finite number in \[0, inf"):
        choose_n_synergies(A, tol=-1.0)
    with pytest.raises(ConfigError, match=r"line_mse must be a mean squared error >= 0"):
        choose_n_synergies(A, line_mse=-1.0)
    with pytest.raises(ConfigError, match=r"no number of synergies up to 2 reaches VAF 1.0 with "
                                          r"a straight tail"):
        choose_n_synergies(A, threshold=1.0, max_synergies=2, max_iter=50)


def test_selection_arguments_and_edge_cases() -> None:
    A = _synergy_data(3, 2)
    # the centered curve is the default: at threshold 0.9 the uncentered VAF stops earlier (1 < 2)
    curve_u, curve_c = vaf_curve(A, 8, max_iter=500), vaf_curve(A, 8, centered=True, max_iter=500)
    k_u, k_c = int(np.argmax(curve_u >= 0.9)) + 1, int(np.argmax(curve_c >= 0.9)) + 1
    assert k_u < k_c
    assert choose_n_synergies(A, 0.9, line_mse=None, max_iter=500) == k_c
    # signed data: fine for PCA, refused for NMF
    signed = A - A.mean(axis=1, keepdims=True)
    assert vaf_curve(signed, 3, "pca").shape == (3,)
    assert choose_n_synergies(signed, 0.5, "pca") >= 1
    # line_mse = 0 is valid: only tails that are lines exactly (the last two points) pass
    assert choose_n_synergies(A, 0.5, "pca", line_mse=0.0) == 7
    with pytest.raises(ConfigError, match=r"threshold must be a VAF in \(0, 1\], got 0.0"):
        choose_n_synergies(A, threshold=0.0)
    with pytest.raises(ConfigError, match=r"no number of synergies up to 2 reaches VAF 1.0$"):
        choose_n_synergies(A, threshold=1.0, max_synergies=2, line_mse=None, max_iter=50)
    # tails of one or two points are exactly 0; a curve must be 1-D
    assert tail_line_mse([0.3]).tolist() == [0.0]
    assert tail_line_mse([0.1, 0.7]).tolist() == [0.0, 0.0]
    with pytest.raises(ShapeError, match=r"curve must have shape \(any,\), got shape \(2, 2\)"):
        tail_line_mse(np.ones((2, 2)))


def test_the_seed_reaches_every_fit(monkeypatch: pytest.MonkeyPatch) -> None:
    # vaf_curve's k-th entry is the VAF of fit_synergies(A, k, seed=s) with the same defaults
    # (max_iter, tol) exactly, and choose_n_synergies hands its seed (default 0) to vaf_curve
    # (data seed 2). The NMF start (nndsvda) does not use the seed, so a dropped or changed
    # seed cannot change these fits: the spy checks the plumbing itself.
    from ocskills.movement.synergies import selection

    A = _synergy_data(3, 2)
    curve = vaf_curve(A, 3, seed=5)
    for k in (1, 2, 3):
        fit = fit_synergies(A, k, seed=5)
        assert curve[k - 1] == vaf(A, fit.M @ fit.C)
    np.testing.assert_array_equal(vaf_curve(A, 3), vaf_curve(A, 3, seed=0))
    seen: list[object] = []
    real = selection.vaf_curve

    def spy(*args: object, **kwargs: object) -> FloatArray:
        seen.append(args[3] if len(args) > 3 else kwargs.get("seed"))
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(selection, "vaf_curve", spy)
    selection.choose_n_synergies(A, seed=7, max_synergies=3)
    selection.choose_n_synergies(A, max_synergies=3)
    assert seen == [7, 0]
