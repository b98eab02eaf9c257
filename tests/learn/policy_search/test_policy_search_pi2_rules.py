"""PI2 (Sec. 9.2.2) by hand on small sample sets: blocks of the projection, parameters without
activation, integer inputs, one update of the class against ``pi2_delta`` with every option,
the re-used roll-outs, the defaults and every message in full. Tolerance 1e-12 (round-off of
the same sums) unless stated. Written for the survivors of the mutation run (docs/mutation)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    PI2,
    BoxSpace,
    StepRollout,
    pi2_delta,
    pi2_probabilities,
    project_noise,
)

TOL = 1e-12
SPACE = BoxSpace([-1.0, 0.0, 2.0], [1.0, 3.0, 2.5])  # unequal widths


def problem(seed: int, k: int = 4, t: int = 5,
            dim: int = 3) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """theta (dim,), eps (k, t, dim), q (k, t), phi (k,), positive basis (k, t, dim)."""
    rng = np.random.default_rng(seed)
    return (rng.normal(size=dim), rng.normal(size=(k, t, dim)), rng.uniform(size=(k, t)),
            rng.uniform(size=k), rng.uniform(0.1, 1.0, size=(k, t, dim)))


# -- pi2_delta and project_noise ------------------------------------------------------------------
def test_probabilities_of_large_costs_and_of_integers() -> None:
    """S = [1000, 1001] and [0, 1] in a column of 2: P = [1, e^-10] / (1 + e^-10) either way
    (only S - min S enters, so large costs neither underflow nor overflow); integer S."""
    p0 = np.array([1.0, np.exp(-10.0)]) / (1.0 + np.exp(-10.0))
    np.testing.assert_allclose(pi2_probabilities([[1000.0], [1001.0]]), p0[:, None], atol=TOL)
    np.testing.assert_allclose(pi2_probabilities([[0, 7], [1, 7]]),
                               np.c_[p0, [0.5, 0.5]], atol=TOL)


def test_blocks_are_separate_projections_with_shared_probabilities() -> None:
    """Without a control cost S does not depend on the projection, so the blocks [0, 1] and [2]
    give the updates of the two sub-problems (seed 0)."""
    theta, eps, q, phi, g = problem(0)
    got = pi2_delta(theta, eps, q, phi, g, blocks=[np.array([0, 1]), np.array([2])], h=4.0)
    np.testing.assert_allclose(
        got[:2], pi2_delta(theta[:2], eps[..., :2], q, phi, g[..., :2], h=4.0), atol=TOL)
    np.testing.assert_allclose(
        got[2:], pi2_delta(theta[2:], eps[..., 2:], q, phi, g[..., 2:], h=4.0), atol=TOL)
    # one block of all three differs (the projection mixes the parameters)
    assert np.max(np.abs(got - pi2_delta(theta, eps, q, phi, g, h=4.0))) > 1e-3


def test_a_parameter_without_activation_is_left_alone() -> None:
    """g_j = 0 at every step: w_j = 0 and M eps has no j part, so delta_j = 0 (not 0/0)."""
    theta, eps, q, phi, g = problem(1)
    g[..., 1] = 0.0
    got = pi2_delta(theta, eps, q, phi, g)
    assert got[1] == 0.0 and np.all(np.isfinite(got))
    np.testing.assert_allclose(got[[0, 2]], pi2_delta(theta[[0, 2]], eps[..., [0, 2]], q, phi,
                                                      g[..., [0, 2]]), atol=TOL)


def test_integer_noise_and_basis_are_read_as_floats() -> None:
    """eps = [3, 0], g = [1, 1]: M eps = (g^T eps / g^T g) g = [1.5, 1.5] (exact, not truncated
    to the integers' dtype); integer costs and basis in pi2_delta as well."""
    me = project_noise([[[3, 0]]], [[[1, 1]]])
    assert me.dtype == np.float64
    np.testing.assert_array_equal(me, [[[1.5, 1.5]]])
    eps = np.array([[[3, 0]], [[1, 1]]])
    got = pi2_delta(np.zeros(2), eps, [[0], [1]], [0, 0], np.ones((2, 1, 2), dtype=int))
    p0 = 1.0 / (1.0 + np.exp(-10.0))  # S = [0, 1]: P = [p0, 1 - p0]
    np.testing.assert_allclose(got, [1.5 * p0 + (1 - p0)] * 2, atol=TOL)


def test_step_costs_of_the_wrong_shape() -> None:
    with pytest.raises(ShapeError,
                       match=r"^step_costs must have shape \(3, 4\), got shape \(3, 5\)$"):
        pi2_delta(np.zeros(2), np.zeros((3, 4, 2)), np.zeros((3, 5)), np.zeros(3))


# -- the class ----------------------------------------------------------------------------------
def rollouts(noise: FloatArray, seed: int, basis: bool = True) -> list[StepRollout]:
    rng = np.random.default_rng(seed)
    k, t, dim = noise.shape
    return [StepRollout(np.asarray(rng.uniform(size=t)), noise[i], float(rng.uniform()),
                        rng.uniform(0.1, 1.0, (t, dim)) if basis else None) for i in range(k)]


def basis_of(recs: list[StepRollout]) -> FloatArray:
    return np.stack([np.asarray(r.basis) for r in recs])


def test_one_update_is_pi2_delta_with_every_option() -> None:
    """h, blocks, the control cost and theta reach pi2_delta; the new mean is clipped (seed 3)."""
    pi2 = PI2(SPACE, 4, popsize=3, h=4.0, blocks=[[0, 2], [1]], control_cost=0.3, seed=3)
    theta = pi2.mean
    params, noise = pi2.ask_steps()
    recs = rollouts(noise, 4)
    pi2.tell_rollouts(params, recs)
    delta = pi2_delta(theta, noise, np.stack([r.step_costs for r in recs]),
                      np.array([r.final_cost for r in recs]), basis_of(recs),
                      blocks=[np.array([0, 2]), np.array([1])], h=4.0, control_cost=0.3)
    np.testing.assert_allclose(pi2.mean, SPACE.clip(theta + delta), atol=TOL)
    # without blocks: one projection over all parameters (not M = I)
    plain = PI2(SPACE, 4, popsize=3, seed=3)
    params, noise = plain.ask_steps()
    recs = rollouts(noise, 4)
    plain.tell_rollouts(params, recs)
    delta = pi2_delta(theta, noise, np.stack([r.step_costs for r in recs]),
                      np.array([r.final_cost for r in recs]), basis_of(recs))
    np.testing.assert_allclose(plain.mean, SPACE.clip(theta + delta), atol=TOL)


def test_empty_blocks_are_accepted() -> None:
    """blocks=[]: every parameter keeps M = I; a block without indices projects nothing, so
    [[0, 1, 2], []] is the projection of one block of all (seed 5)."""
    for blocks, as_delta in (([], []), ([[0, 1, 2], []], [np.arange(3)])):
        pi2 = PI2(SPACE, 2, popsize=2, blocks=blocks, seed=5)
        theta = pi2.mean
        params, noise = pi2.ask_steps()
        recs = rollouts(noise, 6)
        pi2.tell_rollouts(params, recs)
        g = basis_of(recs)
        q = np.stack([r.step_costs for r in recs])
        phi = np.array([r.final_cost for r in recs])
        d = pi2_delta(theta, noise, q, phi, g, blocks=as_delta)
        np.testing.assert_allclose(pi2.mean, SPACE.clip(theta + d), atol=TOL)
    np.testing.assert_array_equal(project_noise(noise, g, []), noise)


def test_reused_rollouts_are_the_lowest_costs_first_in_sample_order() -> None:
    """n_reuse = 7 of 40 roll-outs with 14 tied lowest costs: the first 7 of them by sample
    order (numpy's default sort is not stable at 40 entries); the next update uses them with
    their noise re-expressed around the new mean (seed 7)."""
    pi2 = PI2(SPACE, 2, popsize=40, n_reuse=7, seed=7)
    theta0 = pi2.mean
    params, noise = pi2.ask_steps()
    costs = np.ones(40)
    costs[::3] = 0.0
    recs = [StepRollout(np.array([c, 0.0]), noise[i]) for i, c in enumerate(costs)]
    pi2.tell_rollouts(params, recs)
    kept = pi2.state_dict()["algorithm"]["reuse"]
    for (x, r), i in zip(kept, [0, 3, 6, 9, 12, 15, 18], strict=True):
        np.testing.assert_array_equal(x, theta0 + noise[i])
        np.testing.assert_array_equal(r.noise, recs[i].noise)
    theta1 = pi2.mean
    params, noise2 = pi2.ask_steps()
    new = [StepRollout(np.array([0.5, 0.1 * i]), noise2[i]) for i in range(40)]
    pi2.tell_rollouts(params, new)
    eps = np.concatenate([noise2, np.stack([x for x, _ in kept]) - theta1])
    q = np.stack([r.step_costs for r in new] + [r.step_costs for _, r in kept])
    np.testing.assert_allclose(pi2.mean, SPACE.clip(theta1 + pi2_delta(theta1, eps, q,
                                                                        np.zeros(47))), atol=TOL)


def test_defaults() -> None:
    pi2 = PI2(SPACE, 3)
    np.testing.assert_array_equal(pi2.exploration, [0.05, 0.05, 0.05])
    assert pi2.n_reuse == 0 and pi2.h == 10.0 and pi2.popsize == 10
    assert pi2.decay == 1.0 and pi2.min_exploration == 0.0 and pi2.control_cost == 0.0
    np.testing.assert_array_equal(pi2.mean, SPACE.center)
    params, noise = pi2.ask_steps()
    recs = rollouts(noise, 8, basis=False)
    pi2.tell_rollouts(params, recs)
    assert pi2.state_dict()["algorithm"]["reuse"] == []


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"exploration_rate": 0.0}, r"^exploration_rate must be > 0, got 0\.0$"),
    ({"exploration_rate": np.inf}, r"^exploration_rate must be > 0, got inf$"),
    ({"popsize": 1}, r"^popsize must be an integer >= 2, got 1$"),
    ({"popsize": 2.5}, r"^popsize must be an integer >= 2, got 2\.5$"),
    ({"n_reuse": -1}, r"^n_reuse must be a non-negative integer, got -1$"),
    ({"n_reuse": 1.5}, r"^n_reuse must be a non-negative integer, got 1\.5$"),
    ({"decay": 0.0}, r"^decay must lie in \(0, 1\], got 0\.0$"),
    ({"decay": 1.5}, r"^decay must lie in \(0, 1\], got 1\.5$"),
    ({"h": 0.0}, r"^h must be > 0, got 0\.0$"),
    ({"h": np.inf}, r"^h must be > 0, got inf$"),
    ({"min_exploration": -0.1}, r"^min_exploration and control_cost must be >= 0$"),
    ({"control_cost": -0.1}, r"^min_exploration and control_cost must be >= 0$"),
    ({"blocks": [[0], [3]]}, r"^block indices must lie in \[0, 3\)$"),
    ({"blocks": [[-1]]}, r"^block indices must lie in \[0, 3\)$"),
    ({"blocks": [[0, 1], [1]]}, r"^a parameter may belong to one block only$"),
])
def test_bad_configuration(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        PI2(SPACE, 3, **kwargs)


def test_bounds_of_the_options_are_accepted() -> None:
    """popsize 2, n_reuse 0, decay 1, h 0.5, exploration 1e-300, a mixed-sign rate vector."""
    PI2(SPACE, 3, popsize=2, n_reuse=0, decay=1.0, h=0.5, exploration_rate=1e-300)
    pi2 = PI2(SPACE, 3, exploration_rate=[0.1, 0.2, 0.3], min_exploration=0.0)
    np.testing.assert_array_equal(pi2.exploration, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(PI2(SPACE, 3, mean=[0.5, 1.0, 2.1]).mean, [0.5, 1.0, 2.1])
    with pytest.raises(BoundsError, match=r"^mean\[0\] = 5 lies outside its range \[-1, 1\]$"):
        PI2(SPACE, 3, mean=[5.0, 1.0, 2.1])


def test_rollouts_of_different_lengths_and_mixed_basis() -> None:
    pi2 = PI2(SPACE, 3, popsize=2, seed=0)
    params, noise = pi2.ask_steps()
    recs = [StepRollout(np.ones(3), noise[0]), StepRollout(np.ones(4), np.zeros((4, 3)))]
    with pytest.raises(ShapeError, match=r"^rollouts \(all must have the same number of steps\) "
                                         r"must have shape \(3,\), got shape \(3, 4\)$"):
        pi2.tell_rollouts(params, recs)
    recs = [StepRollout(np.ones(3), noise[0], basis=np.ones((3, 3))),
            StepRollout(np.ones(3), noise[1])]
    with pytest.raises(ConfigError, match=r"^either every roll-out carries basis activations "
                                          r"or none does$"):
        pi2.tell_rollouts(params, recs)
