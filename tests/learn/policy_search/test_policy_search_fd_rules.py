"""Finite differences (Sec. 9.3.1.1) by hand: the candidates from the generator's normals, one
update on a linear cost against its exact gradient, the clips at the bounds, the defaults and
the messages in full. Tolerance 1e-12 (round-off) unless stated. Written for the survivors of
the mutation run (docs/mutation)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import BoxSpace, FiniteDifference, fd_gradient

TOL = 1e-12
SPACE = BoxSpace([-1.0, 0.0, 2.0], [1.0, 3.0, 2.5])  # unequal widths
C = np.array([1.0, -2.0, 4.0])


def linear_cost(params: FloatArray) -> FloatArray:
    """J(w) = 3 + c^T w: in unit coordinates dJ/du = c * width."""
    return 3.0 + np.atleast_2d(params) @ C


def test_candidates_are_the_mean_and_the_scaled_normals() -> None:
    """Row 0 the mean; one-sided: u + sigma z_j; symmetric: pairs u + sigma z_j, u - sigma z_j
    in that order (z of default_rng(seed), seed 1)."""
    u0 = SPACE.to_unit(np.array([0.2, 1.0, 2.3]))
    sigma = np.array([0.01, 0.02, 0.03])
    fd = FiniteDifference(SPACE, mean=SPACE.from_unit(u0), perturbation=sigma,
                          n_perturbations=4, symmetric=False, seed=1)
    d = np.random.default_rng(1).standard_normal((4, 3)) * sigma
    np.testing.assert_allclose(SPACE.to_unit(fd.ask()), np.vstack([u0, u0 + d]), atol=TOL)
    fd = FiniteDifference(SPACE, mean=SPACE.from_unit(u0), perturbation=sigma,
                          n_perturbations=4, seed=1)
    d = np.random.default_rng(1).standard_normal((2, 3)) * sigma
    np.testing.assert_allclose(SPACE.to_unit(fd.ask()),
                               np.vstack([u0, u0 + d[0], u0 - d[0], u0 + d[1], u0 - d[1]]),
                               atol=TOL)


def test_candidates_are_clipped_into_the_box() -> None:
    """A perturbation of 2 (unit coordinates) from the center: both bounds are reached (seed 2)."""
    fd = FiniteDifference(SPACE, perturbation=2.0, n_perturbations=6, symmetric=False, seed=2)
    d = np.random.default_rng(2).standard_normal((6, 3)) * 2.0
    u = np.clip(0.5 + d, 0.0, 1.0)
    assert np.any(u == 0.0) and np.any(u == 1.0)
    np.testing.assert_allclose(fd.ask()[1:], SPACE.from_unit(u), atol=TOL)


@pytest.mark.parametrize("symmetric", [False, True])
def test_one_update_steps_along_the_exact_gradient_of_a_linear_cost(symmetric: bool) -> None:
    """J linear: Delta J = Delta U (c * width) exactly, so u <- u - alpha c * width
    (seed 3; 1e-10: round-off of the least squares on perturbations of 0.01)."""
    fd = FiniteDifference(SPACE, perturbation=0.01, learning_rate=0.02, symmetric=symmetric,
                          seed=3)
    u0 = SPACE.to_unit(fd.mean)
    x = fd.ask()
    fd.tell(x, linear_cost(x))
    np.testing.assert_allclose(SPACE.to_unit(fd.mean), u0 - 0.02 * C * SPACE.width, atol=1e-10)


def test_a_step_past_the_bounds_stops_at_them() -> None:
    """learning_rate 10 on the linear cost: u = clip(0.5 - 10 c width) lies at the bounds, and
    the next candidates start from there (seed 4)."""
    fd = FiniteDifference(SPACE, perturbation=0.01, learning_rate=10.0, symmetric=False, seed=4)
    x = fd.ask()
    fd.tell(x, linear_cost(x))
    expected = SPACE.from_unit(np.clip(0.5 - 10.0 * C * SPACE.width, 0.0, 1.0))
    np.testing.assert_array_equal(expected, [-1.0, 3.0, 2.0])
    np.testing.assert_allclose(fd.ask()[0], expected, atol=TOL)


def test_defaults_and_arguments_reach_the_search() -> None:
    fd = FiniteDifference(SPACE)
    np.testing.assert_array_equal(fd.perturbation, [0.05, 0.05, 0.05])
    assert fd.learning_rate == 0.1 and fd.n_perturbations == 6 and fd.popsize == 7
    assert fd.symmetric is True
    np.testing.assert_allclose(fd.mean, SPACE.center, atol=TOL)
    np.testing.assert_allclose(FiniteDifference(SPACE, mean=[0.5, 1.0, 2.1]).mean,
                               [0.5, 1.0, 2.1], atol=TOL)
    np.testing.assert_array_equal(FiniteDifference(SPACE, seed=5).ask(),
                                  FiniteDifference(SPACE, seed=5).ask())
    assert not np.array_equal(FiniteDifference(SPACE, seed=5).ask(),
                              FiniteDifference(SPACE, seed=6).ask())
    # the smallest J: dim one-sided perturbations; an even J that is no multiple of 3
    assert FiniteDifference(SPACE, n_perturbations=3, symmetric=False).popsize == 4
    assert FiniteDifference(SPACE, n_perturbations=4).popsize == 5


def test_fd_gradient_messages() -> None:
    with pytest.raises(ShapeError,
                       match=r"^perturbations must have shape \(any, any\), got shape \(3,\)$"):
        fd_gradient(np.ones(3), np.ones(3))
    with pytest.raises(ShapeError,
                       match=r"^cost_differences must have shape \(4,\), got shape \(3,\)$"):
        fd_gradient(np.ones((4, 2)), np.ones(3))


def test_one_sided_j_below_dim_is_refused() -> None:
    with pytest.raises(ConfigError,
                       match=r"^n_perturbations must be an integer >= dim = 3, got 2$"):
        FiniteDifference(SPACE, n_perturbations=2, symmetric=False)
