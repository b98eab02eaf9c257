"""The ch. 9 update rules by hand on small sample sets (REINFORCE, GPOMDP, eNAC, PoWER, CEM,
CMA-ES): loops over roll-outs and steps written from the equations of the modules' docstrings,
against the vectorized code, to round-off (1e-12 unless stated); the defaults and the options
reaching the update. Written for the survivors of the mutation run (docs/mutation)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError, SolverError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    CEM,
    CMAES,
    ENAC,
    GPOMDP,
    REINFORCE,
    BoxSpace,
    PoWER,
    enac_gradient,
    gpomdp_gradient,
    power_delta,
    reinforce_gradient,
)
from ocskills.learn.policy_search.cem import cem_refit
from ocskills.learn.policy_search.power import power_weights
from ocskills.learn.policy_search.reinforce import optimal_baseline

SPACE = BoxSpace.uniform(2, 0.0, 1.0)
SIGMA = np.array([0.1, 0.2])
TOL = 1e-12


def sample(seed: int, k: int = 4, t: int = 3, dim: int = 2) -> tuple[FloatArray, FloatArray]:
    """Noise e (k, t, dim) of scale SIGMA and positive step costs q (k, t)."""
    rng = np.random.default_rng(seed)
    return rng.standard_normal((k, t, dim)) * SIGMA[:dim], rng.uniform(0.1, 2.0, (k, t))


# -- optimal baseline, REINFORCE, GPOMDP ----------------------------------------------------------
def test_optimal_baseline_by_hand_and_zero_scores() -> None:
    """b_i = sum_k psi_ki^2 R_k / sum_k psi_ki^2; a parameter whose scores are all 0 gets 0."""
    psi = np.array([[1.0, 0.0], [2.0, 0.0], [-1.0, 0.0]])
    r = np.array([3.0, 1.0, 2.0])
    np.testing.assert_allclose(optimal_baseline(psi, r), [(3 + 4 + 2) / 6, 0.0], atol=TOL)
    # returns of shape psi.shape[:-1] (per step): a baseline per (step, parameter)
    psi3 = np.stack([psi, 2 * psi], axis=1)  # (3, 2, 2)
    r2 = np.stack([r, r + 1.0], axis=1)  # (3, 2)
    np.testing.assert_allclose(optimal_baseline(psi3, r2), [[1.5, 0.0], [2.5, 0.0]], atol=TOL)
    # small scores (sum psi^2 = 0.06 < 1) are divided all the same; one parameter: a scalar
    np.testing.assert_allclose(optimal_baseline(0.1 * psi, r), [1.5, 0.0], atol=TOL)
    assert optimal_baseline(psi[:, 0], r) == pytest.approx(1.5, abs=TOL)
    assert optimal_baseline(psi[:, 0], r).shape == ()


def reinforce_by_hand(e: FloatArray, q: FloatArray, s: FloatArray) -> FloatArray:
    k, _, dim = e.shape
    cost = [float(np.sum(q[j])) for j in range(k)]
    psi = [np.sum(e[j], axis=0) / s**2 for j in range(k)]
    b = [sum(psi[j][i] ** 2 * cost[j] for j in range(k)) / sum(psi[j][i] ** 2 for j in range(k))
         for i in range(dim)]
    return np.array([sum(psi[j][i] * (cost[j] - b[i]) for j in range(k)) / k
                     for i in range(dim)])


def gpomdp_by_hand(e: FloatArray, q: FloatArray, s: FloatArray) -> FloatArray:
    k, t_len, dim = e.shape
    cum = np.zeros_like(e)
    for j in range(k):
        for t in range(t_len):
            cum[j, t] = sum(e[j, i] for i in range(t + 1)) / s**2
    g = np.zeros(dim)
    for t in range(t_len):
        for i in range(dim):
            b = sum(cum[j, t, i] ** 2 * q[j, t] for j in range(k)) / sum(
                cum[j, t, i] ** 2 for j in range(k))
            g[i] += sum(cum[j, t, i] * (q[j, t] - b) for j in range(k)) / k
    return g


@pytest.mark.parametrize("seed", [0, 1])
def test_reinforce_and_gpomdp_by_hand(seed: int) -> None:
    """The likelihood-ratio gradients of Sec. 9.2.1 as loops (K = 4, T = 3, dim = 2)."""
    e, q = sample(seed)
    np.testing.assert_allclose(reinforce_gradient(e, q, SIGMA), reinforce_by_hand(e, q, SIGMA),
                               rtol=1e-12, atol=TOL)
    np.testing.assert_allclose(gpomdp_gradient(e, q, SIGMA), gpomdp_by_hand(e, q, SIGMA),
                               rtol=1e-12, atol=TOL)


# -- eNAC ------------------------------------------------------------------------------------------
def test_enac_recovers_an_exactly_linear_cost_and_its_baseline() -> None:
    """C_k = a^T sum_t psi_kt + J: the regression returns g_NAC = a and J exactly (1e-10)."""
    e, _ = sample(2, k=5)
    a, j0 = np.array([0.3, -1.2]), 2.5
    cost = (e.sum(axis=1) / SIGMA**2) @ a + j0
    q = np.zeros((5, 3))
    q[:, 1] = cost  # only the episode sum enters
    g, base = enac_gradient(e, q, SIGMA)
    np.testing.assert_allclose(g, a, atol=1e-10)
    assert base == pytest.approx(j0, abs=1e-10)


# -- PoWER -----------------------------------------------------------------------------------------
def test_power_weights_by_hand() -> None:
    """Q = exp(-h (S - min) / (max - min)) per step; a step of equal costs-to-go gives Q = 1."""
    s = np.array([[1.0, 2.0], [3.0, 2.0], [2.0, 2.0]])
    q = power_weights(s, 2.0)
    np.testing.assert_allclose(q[:, 0], np.exp(-2.0 * np.array([0.0, 1.0, 0.5])), atol=TOL)
    np.testing.assert_allclose(q[:, 1], 1.0, atol=TOL)


def power_by_hand(e: FloatArray, q: FloatArray, s: FloatArray, g: FloatArray | None,
                  h: float) -> FloatArray:
    k, t_len, dim = e.shape
    stg = np.array([[sum(q[j, t:]) for t in range(t_len)] for j in range(k)])
    weights = np.zeros((k, t_len))
    for t in range(t_len):
        lo, hi = min(stg[:, t]), max(stg[:, t])
        weights[:, t] = [np.exp(-h * (stg[j, t] - lo) / (hi - lo)) for j in range(k)]
    num, den = np.zeros(dim), np.zeros(dim)
    for j in range(k):
        for t in range(t_len):
            w = np.ones(dim) if g is None else g[j, t] ** 2 / np.sum(g[j, t] ** 2 * s**2)
            num += w * e[j, t] * weights[j, t]
            den += w * weights[j, t]
    return num / den


@pytest.mark.parametrize("with_basis", [False, True])
def test_power_delta_by_hand(with_basis: bool) -> None:
    """eq. (9.3)'s EM step with W_t = diag(g^2 / sum g^2 sigma^2) or I, h = 3 (seed 4)."""
    e, q = sample(4)
    g = np.random.default_rng(5).uniform(0.1, 1.0, e.shape) if with_basis else None
    np.testing.assert_allclose(power_delta(e, q, SIGMA, g, h=3.0),
                               power_by_hand(e, q, SIGMA, g, 3.0), rtol=1e-12, atol=TOL)


def test_power_delta_with_small_weights() -> None:
    """sigma = 1 and a weak second activation: sum of W_t Q_t below 1 for it, still divided."""
    e, q = sample(12)
    s = np.ones(2)
    g = np.ones_like(e)
    g[..., 1] = 0.01
    np.testing.assert_allclose(power_delta(e, q, s, g, h=3.0), power_by_hand(e, q, s, g, 3.0),
                               rtol=1e-12, atol=TOL)


def test_power_zero_activations_drop_out() -> None:
    """A step whose activations are all 0 has W_t = 0; a parameter never active moves 0."""
    e, q = sample(6)
    g = np.ones_like(e)
    g[:, 1, :] = 0.0  # step 1 inactive
    g[:, :, 1] = 0.0  # parameter 1 never active
    d = power_delta(e, q, SIGMA, g, h=3.0)
    # W_t = 1 / sigma_0^2 on steps 0 and 2 (cancels); Q from the cost-to-go of all steps
    stg = np.cumsum(q[:, ::-1], axis=1)[:, ::-1]
    w = power_weights(stg, 3.0)[:, [0, 2]]
    ref = np.sum(w * e[:, [0, 2], 0]) / np.sum(w)
    assert d[0] == pytest.approx(ref, abs=TOL)
    assert d[1] == 0.0
    assert np.all(np.isfinite(d))


# -- the learners' steps, defaults -----------------------------------------------------------------
@pytest.mark.parametrize(("cls", "grad"), [(REINFORCE, reinforce_gradient),
                                           (GPOMDP, gpomdp_gradient),
                                           (ENAC, lambda e, q, s: enac_gradient(e, q, s)[0])])
def test_gradient_step_is_minus_the_learning_rate_times_the_gradient(cls: type, grad: object
                                                                     ) -> None:
    e, q = sample(7, k=5)
    search = cls(SPACE, 3, exploration_rate=SIGMA, learning_rate=0.3)
    np.testing.assert_allclose(search._delta(e, q, None), -0.3 * grad(e, q, SIGMA),  # type: ignore[operator]
                               rtol=1e-12, atol=TOL)


def test_power_step_uses_its_h_and_basis() -> None:
    """PoWER._delta is power_delta with the search's sigma, h and the roll-outs' activations."""
    e, q = sample(8)
    g = np.random.default_rng(9).uniform(0.1, 1.0, e.shape)
    search = PoWER(SPACE, 3, exploration_rate=SIGMA, h=2.0)
    np.testing.assert_allclose(search._delta(e, q, None), power_delta(e, q, SIGMA, None, 2.0),
                               atol=TOL)
    np.testing.assert_allclose(search._delta(e, q, g), power_by_hand(e, q, SIGMA, g, 2.0),
                               rtol=1e-12, atol=TOL)


def test_power_delta_default_h_is_10() -> None:
    e, q = sample(10)
    np.testing.assert_allclose(power_delta(e, q, SIGMA), power_by_hand(e, q, SIGMA, None, 10.0),
                               rtol=1e-12, atol=TOL)


def test_power_weights_bad_input() -> None:
    with pytest.raises(ShapeError,
                       match=r"^cost_to_go must have shape \(any, any\), got shape \(3,\)$"):
        power_weights(np.ones(3), 1.0)
    with pytest.raises(NonFiniteError, match=r"^cost_to_go must be finite"):
        power_weights(np.array([[1.0, np.nan]]), 1.0)


@pytest.mark.parametrize("cls", [REINFORCE, GPOMDP, ENAC, PoWER])
def test_step_search_defaults(cls: type) -> None:
    """learning_rate 0.01 (h 10 for PoWER), sigma 0.05, K = 10, noise per step, box center."""
    search = cls(SPACE, 3)
    assert search.popsize == 10 and search.noise_mode == "step"
    np.testing.assert_array_equal(search.sigma, [0.05, 0.05])
    np.testing.assert_array_equal(search.mean, [0.5, 0.5])
    if cls is PoWER:
        assert search.h == 10.0
    else:
        assert search.learning_rate == 0.01
    e, q = sample(9, k=5)
    assert cls(SPACE, 3, seed=1)._delta(e, q, None).shape == (2,)


@pytest.mark.parametrize("cls", [REINFORCE, GPOMDP, ENAC, PoWER])
def test_step_search_arguments_reach_the_base(cls: type) -> None:
    """mean, exploration_rate, popsize, noise and seed are passed on (seeds 3, 3, 4)."""
    a = cls(SPACE, 3, mean=[0.2, 0.7], exploration_rate=SIGMA, popsize=4, noise="episode",
            seed=3)
    np.testing.assert_allclose(a.mean, [0.2, 0.7], atol=TOL)
    np.testing.assert_array_equal(a.sigma, SIGMA)
    assert a.popsize == 4 and a.noise_mode == "episode"
    b = cls(SPACE, 3, mean=[0.2, 0.7], exploration_rate=SIGMA, popsize=4, noise="episode",
            seed=3)
    c = cls(SPACE, 3, mean=[0.2, 0.7], exploration_rate=SIGMA, popsize=4, noise="episode",
            seed=4)
    np.testing.assert_array_equal(a.ask_steps()[1], b.ask_steps()[1])
    assert not np.array_equal(a.ask_steps()[1], c.ask_steps()[1])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"learning_rate": 0.0}, r"^learning_rate must be finite and > 0, got 0\.0$"),
    ({"learning_rate": np.inf}, r"^learning_rate must be finite and > 0, got inf$"),
])
def test_reinforce_bad_learning_rate(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        REINFORCE(SPACE, 3, **kwargs)


def test_power_bad_h() -> None:
    with pytest.raises(ConfigError, match=r"^h must be finite and > 0, got -1\.0$"):
        PoWER(SPACE, 3, h=-1.0)


# -- CEM -------------------------------------------------------------------------------------------
def test_cem_one_update_by_hand() -> None:
    """lambda = 0.5, epsilon = 0.01, 3 of 10 elites: mean and covariance of Sec. 9.3.2 (seed 3)."""
    space = BoxSpace(lower=[0.0, -2.0], upper=[1.0, 2.0])
    search = CEM(space, exploration_rate=[0.2, 0.1], popsize=10, elite_fraction=0.3,
                 smoothing=0.5, ridge=0.01, seed=3)
    assert search.n_elite == 3 and search.popsize == 10
    params = search.ask()
    costs = np.arange(10.0)[::-1].copy()  # the last three rows are the elites
    u = space.to_unit(params)[-3:]
    mu = u.mean(axis=0)
    cov = sum(np.outer(x - mu, x - mu) for x in u) / 3
    search.tell(params, costs)
    np.testing.assert_allclose(space.to_unit(search.mean), 0.5 * 0.5 + 0.5 * mu, atol=TOL)
    np.testing.assert_allclose(search.covariance,
                               0.5 * np.diag([0.04, 0.01]) + 0.5 * (cov + 0.01 * np.eye(2)),
                               atol=TOL)


def test_cem_defaults_and_elite_count() -> None:
    """popsize 20, 20 % elites (4), no smoothing, ridge 1e-8, Sigma_0 = diag(0.1^2)."""
    search = CEM(SPACE)
    assert (search.popsize, search.n_elite, search.smoothing, search.ridge) == (20, 4, 1.0, 1e-8)
    np.testing.assert_allclose(search.covariance, np.diag([0.01, 0.01]), rtol=1e-15, atol=0)
    assert CEM(SPACE, popsize=10, elite_fraction=0.01).n_elite == 1  # at least one elite
    assert CEM(SPACE, popsize=10, elite_fraction=0.36).n_elite == 4  # rounded, not truncated
    assert CEM(SPACE, popsize=10, elite_fraction=1.0).n_elite == 10


def test_cem_mean_is_clipped_into_the_cube() -> None:
    """Elites on the bound with no smoothing: the unit mean stays in [0, 1]."""
    search = CEM(SPACE, mean=[1.0, 0.0], exploration_rate=0.3, popsize=10, seed=0)
    p = search.ask()
    search.tell(p, -p[:, 0] + p[:, 1])
    m = SPACE.to_unit(search.mean)
    assert np.all((m >= 0.0) & (m <= 1.0))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"popsize": 1}, r"^popsize must be an integer >= 2, got 1$"),
    ({"popsize": 2.5}, r"^popsize must be an integer >= 2, got 2\.5$"),
    ({"elite_fraction": 0.0}, r"^elite_fraction must lie in \(0, 1\], got 0\.0$"),
    ({"elite_fraction": 1.5}, r"^elite_fraction must lie in \(0, 1\], got 1\.5$"),
    ({"smoothing": 0.0}, r"^smoothing must lie in \(0, 1\], got 0\.0$"),
    ({"smoothing": 1.01}, r"^smoothing must lie in \(0, 1\], got 1\.01$"),
    ({"ridge": -1e-3}, r"^ridge must be finite and >= 0, got -0\.001$"),
    ({"ridge": np.nan}, r"^ridge must be finite and >= 0, got nan$"),
])
def test_cem_bad_options(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        CEM(SPACE, **kwargs)


def test_cem_edge_options_are_accepted() -> None:
    """elite_fraction = 1, smoothing = 1, ridge = 0, popsize = 2 lie inside the valid ranges."""
    search = CEM(SPACE, popsize=2, elite_fraction=1.0, smoothing=1.0, ridge=0.0)
    assert (search.popsize, search.n_elite, search.ridge) == (2, 2, 0.0)


# -- CMA-ES ----------------------------------------------------------------------------------------
def test_cmaes_hands_its_options_to_pycma() -> None:
    """sigma0 = exploration_rate, the mean in the cube, popsize, extra options, bounds [0, 1]."""
    space = BoxSpace(lower=[0.0, -2.0, 0.0], upper=[1.0, 2.0, 4.0])
    s = CMAES(space, mean=[0.25, 1.0, 1.0], exploration_rate=0.07, popsize=6, seed=0,
              options={"CMA_diagonal": True, "tolfun": 1e-3})
    es = s._es
    assert s.sigma == 0.07 and s.popsize == 6 and s.exploration_rate == 0.07
    np.testing.assert_allclose(es.mean, [0.25, 0.75, 0.25], atol=TOL)
    np.testing.assert_allclose(s.mean, [0.25, 1.0, 1.0], atol=TOL)
    assert es.opts["CMA_diagonal"] is True and es.opts["tolfun"] == 1e-3
    assert es.opts["bounds"] == [0.0, 1.0] and es.opts["verbose"] == -9
    assert np.isnan(es.opts["seed"])
    assert CMAES(BoxSpace.uniform(4, 0.0, 1.0)).popsize == 4 + int(3 * np.log(4))  # pycma's


def test_cmaes_stop_reason_and_reserved_options() -> None:
    """No criterion met at the start; equal costs meet tolfun; reserved options are refused."""
    s = CMAES(SPACE, popsize=4, seed=0, options={"tolfun": 1e-3, "tolflatfitness": 1})
    assert s.stop_reason is None
    for _ in range(3):
        x = s.ask()
        s.tell(x, np.ones(4))
    assert s.stop_reason is not None and "=" in s.stop_reason
    for key in ("randn", "seed", "verbose", "popsize", "bounds", "POPSIZE", "Seed"):
        with pytest.raises(ConfigError, match=rf"^pycma options \['{key}'\] are set by CMAES; "
                                              r"pass them as arguments$"):
            CMAES(SPACE, options={key: 1})  # pycma reads option keys case-blind


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"popsize": 1}, r"^popsize must be an integer >= 2, got 1$"),
    ({"popsize": 3.5}, r"^popsize must be an integer >= 2, got 3\.5$"),
    ({"exploration_rate": np.inf}, r"^exploration_rate must be > 0, got inf$"),
    ({"options": {"CMA_nonsense_option": 1}}, r"^pycma rejected the CMA-ES configuration: "),
])
def test_cmaes_bad_configuration(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        CMAES(SPACE, **kwargs)


def test_cmaes_popsize_two_is_accepted() -> None:
    assert CMAES(SPACE, popsize=2, seed=0).popsize == 2


def test_cmaes_restored_twice_continues_identically() -> None:
    """a -> b (state_dict) -> 2 iterations -> c: c repeats b's candidates exactly (seed 1), and
    the exploration rate and the shared generator survive each restore."""
    a = CMAES(SPACE, exploration_rate=0.2, popsize=4, seed=1)
    for _ in range(2):
        x = a.ask()
        a.tell(x, np.sum((x - 0.3) ** 2, axis=1))
    b = CMAES(SPACE, seed=7)
    b.load_state_dict(a.state_dict())
    assert b.exploration_rate == 0.2
    for _ in range(2):
        x = b.ask()
        b.tell(x, np.sum((x - 0.3) ** 2, axis=1))
    c = CMAES(SPACE, seed=8)
    c.load_state_dict(b.state_dict())
    assert c._es.opts["randn"].rng is c._rng
    np.testing.assert_array_equal(c.ask(), b.ask())


def test_power_basis_of_the_wrong_shape() -> None:
    e, q = sample(11)
    with pytest.raises(ShapeError,
                       match=r"^basis must have shape \(4, 3, 2\), got shape \(4, 3\)$"):
        power_delta(e, q, SIGMA, np.ones((4, 3)))


def test_cem_refit_breaks_ties_by_sample_order() -> None:
    """14 tied lowest costs among 40: the 7 elites are the first 7 of them (seed 13)."""
    x = np.random.default_rng(13).standard_normal((40, 2))
    c = np.zeros(40)
    c[::3] = -1.0
    mean, _ = cem_refit(x, c, 7)
    np.testing.assert_allclose(mean, x[[0, 3, 6, 9, 12, 15, 18]].mean(axis=0), atol=TOL)


def test_cem_arguments_reach_the_search() -> None:
    """mean, seed and the name in the rate's message (seeds 2, 2, 3)."""
    a = CEM(SPACE, mean=[0.2, 0.9], seed=2)
    np.testing.assert_allclose(a.mean, [0.2, 0.9], atol=TOL)
    np.testing.assert_array_equal(a.ask(), CEM(SPACE, mean=[0.2, 0.9], seed=2).ask())
    assert not np.array_equal(a.ask(), CEM(SPACE, mean=[0.2, 0.9], seed=3).ask())
    with pytest.raises(ConfigError, match=r"^exploration_rate must be a scalar or have shape "
                                          r"\(2,\), got \[0\.1, 0\.2, 0\.3\]$"):
        CEM(SPACE, exploration_rate=[0.1, 0.2, 0.3])


def test_enac_accepts_exactly_dim_plus_one_rollouts() -> None:
    """K = dim + 1 = 3: the regression is square and interpolates C_k = a^T psi_k + J (1e-9)."""
    e, _ = sample(14, k=3)
    cost = (e.sum(axis=1) / SIGMA**2) @ np.array([1.0, 2.0]) - 0.5
    q = np.zeros((3, 3))
    q[:, 0] = cost
    g, base = enac_gradient(e, q, SIGMA)
    np.testing.assert_allclose(g, [1.0, 2.0], atol=1e-9)
    assert base == pytest.approx(-0.5, abs=1e-9)


def test_cmaes_default_rate_and_pycma_failures_become_solver_errors() -> None:
    """sigma0 = 0.1 by default; an exception inside pycma's ask or tell is a SolverError that
    names the step and keeps pycma's message."""
    s = CMAES(SPACE, popsize=4, seed=0)
    assert s.sigma == 0.1 and s.exploration_rate == 0.1
    x = s.ask()

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("boom")

    s._es.tell = broken
    with pytest.raises(SolverError, match=r"^pycma tell failed: boom$"):
        s.tell(x, np.ones(4))
    s._es.ask = broken
    with pytest.raises(SolverError, match=r"^pycma ask failed: boom$"):
        s.ask()
