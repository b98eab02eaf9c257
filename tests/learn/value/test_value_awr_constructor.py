"""AwrFqi's constructor: the seed reaches the generator, alpha0's lower bound is 0, and the
state metric is checked against the state dimension (mutation-test survivors, issue 16)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression import TabularRegressor
from ocskills.learn.value import AwrFqi


def make(n_s: int = 1, metric: list[float] | None = None, **kw: object) -> AwrFqi:
    """An AwrFqi on a 1-d action box [-1, 1] with tabular regressors."""
    return AwrFqi(n_s, [-1.0], [1.0], [2.0] * n_s if metric is None else metric,
                  TabularRegressor(), TabularRegressor(), **kw)  # type: ignore[arg-type]


def test_seed_reaches_the_generator() -> None:
    """seed=11 gives the draws of default_rng(11) (exactly); another seed gives others."""
    draws = make(seed=11).rng.integers(2**62, size=4)
    np.testing.assert_array_equal(draws, np.random.default_rng(11).integers(2**62, size=4))
    assert not np.array_equal(draws, make(seed=12).rng.integers(2**62, size=4))


@pytest.mark.parametrize("alpha0", [0.0, 0.5])
def test_alpha0_may_be_zero_or_below_one(alpha0: float) -> None:
    """alpha0 >= 0 is valid (0: no prior weight of sigma_init^2); it is kept as given."""
    learner = make(alpha0=alpha0)
    assert learner.alpha0 == alpha0 and learner.policy_model.alpha0 == alpha0


def test_state_metric_must_have_the_state_dimension() -> None:
    """A metric of length 1 for n_s = 2 is refused with the shape in the message; the
    bandwidth of a 2-d metric D is 1 / sqrt(2 D_ii) (1e-15)."""
    with pytest.raises(ShapeError, match=r"^metric D must have shape \(2,\), got shape \(1,\)$"):
        make(2, [1.0])
    np.testing.assert_allclose(make(2, [2.0, 0.5]).state_bandwidth, [0.5, 1.0], rtol=1e-15)
    with pytest.raises(ConfigError, match=r"^alpha0 must be >= 0, got -0\.01$"):
        make(alpha0=-0.01)


def test_sigma_init_default_is_half_the_action_range() -> None:
    """Without sigma_init the prior standard deviation is (upper - lower) / 2: 0.5 on the
    asymmetric box [-0.4, 0.6] (1e-15; (upper + lower) / 2 would be 0.1); 0 is a valid prior;
    a sigma_init of the wrong length is refused with its name and both shapes."""
    learner = AwrFqi(1, [-0.4], [0.6], [2.0], TabularRegressor(), TabularRegressor())
    np.testing.assert_allclose(learner.policy_model.sigma_init, [0.5], rtol=1e-15)
    np.testing.assert_array_equal(make(sigma_init=[0.0]).policy_model.sigma_init, [0.0])
    with pytest.raises(ShapeError, match=r"^sigma_init must have shape \(1,\), got shape "
                                         r"\(2,\)$"):
        make(sigma_init=[1.0, 2.0])


def test_a_fresh_learner_has_v0_q0_zero_and_no_weights() -> None:
    """Before the first fit Q_0 = V_0 = 0 (Algorithm 1's start) at any query and there are no
    advantage weights yet (shape (0,))."""
    learner = make()
    z = np.array([[0.3, -0.7], [5.0, 1.0]])
    np.testing.assert_array_equal(learner.q.predict(z), [0.0, 0.0])
    np.testing.assert_array_equal(learner.v.predict(z[:, :1]), [0.0, 0.0])
    assert learner.weights.shape == (0,)


def test_transitions_store_the_validated_float_arrays() -> None:
    """Lists of ints in: states, actions, rewards and next_states are stored as the float64
    arrays check_array made (exact values), not as the lists given."""
    from ocskills.learn.value import Transitions

    t = Transitions([[1]], [[2]], [3], [[4]], [1], [False], [0])  # type: ignore[arg-type]
    for name, value in (("states", [[1.0]]), ("actions", [[2.0]]), ("rewards", [3.0]),
                        ("next_states", [[4.0]])):
        got = getattr(t, name)
        assert isinstance(got, np.ndarray) and got.dtype == np.float64, name
        np.testing.assert_array_equal(got, value)
