"""Optimized LAWER's activations (eqs. (7.6)-(7.9)): gradient, step rule, constraint, solution."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import sparse

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression.tree_kernel import fit_tree_kernel
from ocskills.learn.value.activations import (
    ActivationProblem,
    activation_gradient,
    activation_objective,
    activation_step,
    initial_activations,
    make_problem,
    optimize_activations,
)


def tree_problem(seed: int = 0) -> ActivationProblem:
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1.0, 1.0, (40, 2))
    w = fit_tree_kernel(s, s[:, 0] ** 2, n_trees=10, n_min=5, seed=seed).matrix(s)
    return make_problem(rng.normal(-3.0, 1.0, 40), rng.normal(-3.0, 0.5, 40), w)


def blocks(advantages: list[float], size: int = 4) -> ActivationProblem:
    """Groups of ``size`` states with w = 1 inside a group, 0 across; Q = A, V = 0."""
    n = len(advantages)
    w = sparse.csr_matrix(np.kron(np.eye(n // size), np.ones((size, size))))
    return make_problem(np.asarray(advantages), np.zeros(n), w)


def test_gradient_matches_finite_differences() -> None:
    # central differences of C (eq. (7.8)), h = 1e-6: C is quadratic, so agreement to 1e-7
    prob = tree_problem()
    u = np.random.default_rng(1).uniform(0.0, 1.0, 40)
    g = activation_gradient(u, prob, eta=1.0, lam=0.3)
    h = 1e-6
    fd = np.array([
        (activation_objective(u + h * e, prob, 1.0, 0.3)
         - activation_objective(u - h * e, prob, 1.0, 0.3)) / (2 * h)
        for e in np.eye(40)
    ])
    np.testing.assert_allclose(g, fd, atol=1e-7)


def test_constraint_holds_after_every_step() -> None:
    # after every one of 300 steps: 0 <= u <= 1 and no activation moved by more than 0.01;
    # the unclipped largest move is exactly 0.01 (round-off 1e-12)
    prob = tree_problem(2)
    seen: list[np.ndarray] = [initial_activations(prob.kernel, 1.0)]

    def check(k: int, u: np.ndarray, problem: ActivationProblem) -> None:
        assert np.all((u >= 0.0) & (u <= 1.0))
        assert np.max(np.abs(u - seen[-1])) <= 0.01 + 1e-12
        seen.append(u.copy())

    optimize_activations(seen[0], lambda u: prob, 1.0, 0.025, 300, 100, on_step=check)
    assert len(seen) == 301
    g = activation_gradient(seen[0], prob, 1.0, 0.025)
    free = seen[0] + 0.01 * g / np.abs(g).max()
    if np.all((free >= 0) & (free <= 1)):
        assert np.max(np.abs(seen[1] - seen[0])) == pytest.approx(0.01, abs=1e-12)
    np.testing.assert_allclose(activation_step(np.array([0.999, 0.5]), np.array([1.0, -0.2])),
                               [1.0, 0.498], atol=1e-12)


def test_greedy_solution_in_each_group() -> None:
    # eq. (7.6) on groups of equal states, advantages relative to each group's best (the best
    # has A = 0 or more, as with V the local maximum): the best action of each group gets
    # u = 1 and the others 0, so every summed activation is eta = 1; after 600 steps of at
    # most 0.01 to within 0.02 (the fixed step size keeps the ascent moving near the optimum)
    prob = blocks([0.5, -0.5, -1.0, -2.0, -3.0, 0.0, -2.5, -4.0])
    u, _ = optimize_activations(initial_activations(prob.kernel, 1.0), lambda v: prob,
                                1.0, 1.0, 600, 100)
    np.testing.assert_allclose(u, [1, 0, 0, 0, 0, 1, 0, 0], atol=0.02)
    np.testing.assert_allclose(prob.kernel @ u, 1.0, atol=0.02)


def test_activation_error_vanishes_without_advantages() -> None:
    # A = 0: only the activation error counts; from u = 1 (sum 4 per group of 4) the ascent
    # reaches sum_j w_ij u_j = eta_exp = 2 to within the step size 0.01 per activation
    prob = blocks([0.0] * 8)
    u, _ = optimize_activations(np.ones(8), lambda v: prob, 2.0, 0.025, 200, 50)
    np.testing.assert_allclose(prob.kernel @ u, 2.0, atol=4 * 0.01)
    assert initial_activations(prob.kernel, 2.0) == pytest.approx(np.full(8, 0.5))


def test_refresh_schedule() -> None:
    # refresh at steps 0, M_opt, 2 M_opt, ... : 1000 / 100 -> 10 calls, 250 / 100 -> 3
    for n_opt, calls in ((1000, 10), (250, 3), (0, 1)):
        count: list[int] = []
        prob = blocks([0.0] * 4)

        def refresh(u: np.ndarray, c: list[int] = count, prob: ActivationProblem = prob
                    ) -> ActivationProblem:
            c.append(1)
            return prob

        optimize_activations(np.ones(4), refresh, 1.0, 0.025, n_opt, 100)
        assert len(count) == calls


def test_bad_input() -> None:
    prob = blocks([0.0] * 4)
    with pytest.raises(ConfigError, match="M_opt >= 1"):
        optimize_activations(np.ones(4), lambda u: prob, m_opt=0)
    with pytest.raises(ConfigError, match="eta > 0"):
        optimize_activations(np.ones(4), lambda u: prob, eta=0.0)
    with pytest.raises(ConfigError, match=r"lie in \[0, 1\]"):
        optimize_activations(np.full(4, 2.0), lambda u: prob)
    with pytest.raises(ShapeError, match="activation kernel"):
        make_problem(np.zeros(3), np.zeros(3), sparse.eye(4))
    with pytest.raises(ConfigError, match="positive sum"):
        make_problem(np.zeros(2), np.zeros(2), sparse.csr_matrix((2, 2)))
    with pytest.raises(ConfigError, match="unknown activation start"):
        initial_activations(prob.kernel, 1.0, "zeros")


@pytest.mark.parametrize("rule", ["projected", "raw"])
@pytest.mark.parametrize("kind", ["tree", "gauss"])
def test_compiled_steps_equal_the_numpy_steps_bit_for_bit(kind: str, rule: str) -> None:
    # seed 3: the compiled ascent (no on_step) against activation_step(activation_gradient)
    # step by step (an on_step callback forces that path), 350 steps with a refresh every 100
    # that changes the advantages; equal bit for bit, and u moves (so the steps are not empty)
    from ocskills.learn.regression.kernel_lwr import gaussian_kernel_matrix

    rng = np.random.default_rng(3)
    s = rng.uniform(-1.0, 1.0, (60, 2))
    w = (fit_tree_kernel(s, s[:, 0] ** 2, n_trees=10, n_min=5, seed=3).matrix(s)
         if kind == "tree" else gaussian_kernel_matrix(s, s, [4.0, 4.0]))
    q = rng.normal(-3.0, 1.0, 60)

    def refresh(u: np.ndarray) -> ActivationProblem:
        return make_problem(q, q - rng_adv.normal(0.0, 1.0, 60) * u, w)

    u0 = initial_activations(w, 1.0)
    results = []
    for on_step in (None, lambda k, u, p: None):
        rng_adv = np.random.default_rng(7)
        results.append(optimize_activations(u0, refresh, 1.0, 0.3, 350, 100, rule=rule,
                                            on_step=on_step)[0])
    np.testing.assert_array_equal(results[0], results[1])
    assert np.max(np.abs(results[0] - u0)) > 0.05
    with pytest.raises(ConfigError, match="unknown step rule"):
        optimize_activations(u0, refresh, rule="newton")
