"""FD, PGPE and CEM (Sec. 9.3): gradient estimators against analytic gradients, learning on a
quadratic toy with a known optimum, checkpoints and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteCostError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    CEM,
    PGPE,
    BoxSpace,
    EpisodeBasedSearch,
    FiniteDifference,
    cem_refit,
    fd_gradient,
    optimize,
    pgpe_gradients,
)

SPACE = BoxSpace.uniform(3, -1.0, 1.0)
W_STAR = np.array([0.4, -0.3, 0.6])
A = np.diag([1.0, 4.0, 2.0])  # Hessian of the toy cost in parameter units


def quadratic_cost(params: FloatArray) -> FloatArray:
    """J(w) = 1/2 (w - w*)^T A (w - w*), optimum 0 at w* (inside the box)."""
    d = np.atleast_2d(params) - W_STAR
    return 0.5 * np.einsum("ni,ij,nj->n", d, A, d)


def make(name: str, seed: int) -> EpisodeBasedSearch:
    if name == "fd":
        return FiniteDifference(SPACE, perturbation=0.02, learning_rate=0.1, seed=seed)
    if name == "pgpe":
        return PGPE(SPACE, exploration_rate=0.2, n_pairs=5, seed=seed)
    return CEM(SPACE, exploration_rate=0.3, popsize=20, elite_fraction=0.3, smoothing=0.7,
               seed=seed)


# -- estimators --------------------------------------------------------------------------------
def test_fd_gradient_is_exact_on_a_linear_cost() -> None:
    """dJ = dW g exactly: least squares returns g to round-off (1e-12), seed 0."""
    rng = np.random.default_rng(0)
    g = np.array([1.5, -2.0, 0.25])
    dw = rng.standard_normal((8, 3))
    np.testing.assert_allclose(fd_gradient(dw, dw @ g), g, rtol=0, atol=1e-12)


def test_fd_gradient_matches_the_analytic_gradient_of_a_quadratic() -> None:
    """Perturbations of size 1e-4: the Taylor error is O(1e-4) (tolerance 1e-3), seed 1."""
    rng = np.random.default_rng(1)
    w = np.array([0.0, 0.1, -0.2])
    dw = 1e-4 * rng.standard_normal((12, 3))
    dj = quadratic_cost(w + dw) - quadratic_cost(w)[0]
    np.testing.assert_allclose(fd_gradient(dw, dj), A @ (w - W_STAR), atol=1e-3)


def test_pgpe_gradients_are_unbiased_for_a_quadratic() -> None:
    """E[J] = J(mu) + 1/2 sum A_ii sigma_i^2: dmu = A (mu - w*), dsigma_i = A_ii sigma_i.

    Mean over 200 000 pairs (seed 2) within 5 standard errors of the sample mean.
    """
    rng = np.random.default_rng(2)
    mu, sigma = np.array([0.1, 0.2, -0.1]), np.array([0.3, 0.1, 0.2])
    n = 200_000
    eps = rng.standard_normal((n, 3)) * sigma
    cp, cm = quadratic_cost(mu + eps), quadratic_cost(mu - eps)
    g_mu, g_sigma = pgpe_gradients(eps, cp, cm, sigma, baseline=float(quadratic_cost(mu)[0]))
    per_mu = eps * ((cp - cm) / 2)[:, None] / sigma**2
    per_sigma = (eps**2 - sigma**2) * ((cp + cm) / 2 - quadratic_cost(mu)[0])[:, None] / sigma**3
    np.testing.assert_array_less(np.abs(g_mu - A @ (mu - W_STAR)),
                                 5 * per_mu.std(axis=0) / np.sqrt(n))
    np.testing.assert_array_less(np.abs(g_sigma - np.diag(A) * sigma),
                                 5 * per_sigma.std(axis=0) / np.sqrt(n))


def test_cem_refit_is_the_elite_maximum_likelihood_gaussian() -> None:
    """Mean and biased covariance of the 4 lowest-cost rows, to round-off (1e-14), seed 3."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal((10, 3))
    c = rng.standard_normal(10)
    elite = x[np.argsort(c)[:4]]
    mean, cov = cem_refit(x, c, 4)
    np.testing.assert_allclose(mean, elite.mean(axis=0), rtol=0, atol=1e-14)
    np.testing.assert_allclose(cov, np.cov(elite.T, bias=True), rtol=0, atol=1e-14)


# -- learning ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["fd", "pgpe", "cem"])
def test_each_method_finds_the_optimum_of_the_quadratic(name: str) -> None:
    """From the box center (cost 0.62) to a mean within 0.05 of w* in 3000 episodes, seed 0."""
    search = make(name, seed=0)
    result = optimize(search, quadratic_cost, n_episodes=3000)
    assert np.max(np.abs(result.mean - W_STAR)) < 0.05
    assert quadratic_cost(result.mean)[0] < 1e-2 * quadratic_cost(SPACE.center)[0]


def test_cem_smoothing_keeps_part_of_the_previous_mean() -> None:
    """lambda = 0.5: the new mean lies halfway between the old one and the elite mean (1e-12)."""
    search = CEM(SPACE, exploration_rate=0.2, popsize=10, elite_fraction=0.3, smoothing=0.5,
                 seed=4)
    params = search.ask()
    costs = quadratic_cost(params)
    elite_mean, _ = cem_refit(SPACE.to_unit(params), costs, 3)
    search.tell(params, costs)
    np.testing.assert_allclose(SPACE.to_unit(search.mean), 0.5 * (0.5 + elite_mean), atol=1e-12)


@pytest.mark.parametrize("name", ["fd", "pgpe", "cem"])
def test_a_restored_search_continues_identically(name: str) -> None:
    """state_dict after two iterations; the next candidates agree exactly (seed 5)."""
    a = make(name, seed=5)
    for _ in range(2):
        p = a.ask()
        a.tell(p, quadratic_cost(p))
    b = make(name, seed=99)
    b.load_state_dict(a.state_dict())
    np.testing.assert_array_equal(a.ask(), b.ask())


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("build", "message"), [
    (lambda: FiniteDifference(SPACE, perturbation=0.0),
     r"perturbation must be finite and > 0, got 0\.0"),
    (lambda: FiniteDifference(SPACE, n_perturbations=2),
     r"n_perturbations must be an integer >= dim = 3, got 2"),
    (lambda: FiniteDifference(SPACE, n_perturbations=5),
     r"symmetric perturbations come in pairs, n_perturbations = 5"),
    (lambda: FiniteDifference(SPACE, learning_rate=-1.0),
     r"learning_rate must be finite and > 0, got -1\.0"),
    (lambda: PGPE(SPACE, n_pairs=0), r"n_pairs must be a positive integer, got 0"),
    (lambda: PGPE(SPACE, exploration_rate=[0.1, 0.2]),
     r"exploration_rate must be a scalar or have shape \(3,\), got \[0\.1, 0\.2\]"),
    (lambda: PGPE(SPACE, baseline_rate=1.5), r"baseline_rate must lie in \(0, 1\], got 1\.5"),
    (lambda: CEM(SPACE, elite_fraction=0.0), r"elite_fraction must lie in \(0, 1\], got 0\.0"),
    (lambda: CEM(SPACE, smoothing=2.0), r"smoothing must lie in \(0, 1\], got 2\.0"),
    (lambda: CEM(SPACE, popsize=1), r"popsize must be an integer >= 2, got 1"),
])
def test_bad_configuration_is_a_config_error(build: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build()  # type: ignore[operator]


def test_fd_and_pgpe_reject_batches_of_the_wrong_layout() -> None:
    fd, pgpe = make("fd", 0), make("pgpe", 0)
    p = fd.ask()
    with pytest.raises(ShapeError, match=r"params \(the mean, then the perturbed vectors\) must "
                                         r"have shape \(7, 3\), got shape \(6, 3\)"):
        fd.tell(p[:-1], quadratic_cost(p[:-1]))
    q = pgpe.ask()
    with pytest.raises(ShapeError, match=r"params \(symmetric pairs mu \+ eps, mu - eps\) must "
                                         r"have shape \(10,\), got shape \(9,\)"):
        pgpe.tell(q[:-1], quadratic_cost(q[:-1]))


def test_a_non_finite_cost_is_rejected() -> None:
    search = make("cem", 0)
    p = search.ask()
    c = quadratic_cost(p)
    c[3] = np.nan
    with pytest.raises(NonFiniteCostError, match=r"costs must be finite, one per candidate, "
                                                 r"got costs\[3\] = nan"):
        search.tell(p, c)
