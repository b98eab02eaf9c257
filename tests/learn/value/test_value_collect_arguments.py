"""Data collection (ch. 4.5, ch. 7.3.1): terminal flags, observations, random starts, discounts.

The last transition of an episode that ends in a terminal state is the (only) terminal one,
after 0, 1 and 3 steps of the 1-D LQ task (``x' = x + 0.1 u`` from 1, by hand); wrapped
angles of integer states; ``random_start_task`` refusing tasks without the option (message in
full); ``smdp_gamma = exp(-beta dt)`` at its boundaries. Deterministic; exact comparisons
unless a tolerance is stated.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest
from value_lq_task import LqTask

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray
from ocskills.learn.value import WrappedAngles, collect_transitions, smdp_gamma
from ocskills.learn.value.collect import episode_transitions, random_start_task
from ocskills.tasks import make_task
from ocskills.tasks.base import EpisodicTask


class _Push:
    def act(self, x: FloatArray, t: int) -> FloatArray:
        return np.array([1.0])


class _Ends(LqTask):
    """Terminal above ``bound`` (the start 1 moves by 0.1 a step under u = 1)."""

    bound: float = 1.0

    def terminated(self, x: FloatArray) -> bool:
        return bool(x[0] > self.bound)


def _ends(bound: float) -> _Ends:
    task = _Ends()
    task.bound = bound
    return task


def test_only_the_last_transition_of_a_terminated_episode_is_terminal() -> None:
    rng = np.random.default_rng(0)
    for bound, n in ((0.5, 0), (1.05, 1), (1.25, 3)):
        data, ret = episode_transitions(_ends(bound), _Push(), rng)
        assert data.n == n and data.terminals.dtype == np.bool_
        np.testing.assert_array_equal(data.terminals, [False] * (n - 1) + [True] * min(n, 1))
        x = 1.0 + 0.1 * np.arange(n)  # the states before each step
        assert ret == pytest.approx(-float(np.sum(0.1 * (x**2 + 0.1))), abs=1e-12)
    data, _ = episode_transitions(LqTask(horizon_steps=3), _Push(), rng)  # the horizon: none
    np.testing.assert_array_equal(data.terminals, [False, False, False])


def test_wrapped_angles_of_integer_states_are_floats() -> None:
    obs = WrappedAngles(1)(np.array([[4, 1], [-4, 2]]))
    assert obs.dtype == np.float64
    np.testing.assert_allclose(obs, [[4 - 2 * np.pi, 1.0], [2 * np.pi - 4, 2.0]], rtol=0,
                               atol=1e-15)


class _NotADataclass:
    name = "plain"
    random_start = False


def test_random_starts_need_the_option() -> None:
    task = random_start_task(LqTask())
    assert isinstance(task, LqTask) and task.random_start
    for bad, name in ((make_task("puddle-static"), "puddle-static"),
                      (cast(EpisodicTask, _NotADataclass()), "plain")):
        with pytest.raises(ConfigError, match=rf"^task '{name}' has no random_start option; "
                                              rf"use n_random=0$"):
            random_start_task(bad)
    with pytest.raises(ConfigError, match=r"^task 'puddle-static' has no random_start option"):
        collect_transitions(make_task("puddle-static"), _Push(), 1, 1)


def test_smdp_discount_boundaries_and_messages() -> None:
    assert smdp_gamma(0.0, 0.05) == 1.0  # no discounting is valid
    assert smdp_gamma(0.2, 0.05) == pytest.approx(np.exp(-0.01), rel=1e-15)
    for beta, dt in ((-0.1, 0.05), (0.2, 0.0), (0.2, -1.0), (float("inf"), 0.05),
                     (0.2, float("nan"))):
        with pytest.raises(ConfigError, match=rf"^need beta >= 0 \[1/s\] and dt > 0 \[s\], got "
                                              rf"beta={beta}, dt={dt}$"):
            smdp_gamma(beta, dt)


class _Zero:
    def __init__(self, n_u: int) -> None:
        self.n_u = n_u

    def act(self, x: FloatArray, t: int) -> FloatArray:
        return np.zeros(self.n_u)


def test_episode_counts_and_the_identity_observation() -> None:
    only_random = collect_transitions(LqTask(), _Push(), 0, 2, rng=1, n_steps=2)
    # two episodes of 2 steps, both from random starts (the first drawn first from seed 1)
    starts = only_random.states[::2, 0]
    assert only_random.n == 4 and starts[0] == np.random.default_rng(1).uniform(-1.0, 1.0)
    assert np.all(np.abs(starts) < 1.0) and starts[0] != starts[1]
    puddle = make_task("puddle-static")  # no random_start option: fine without random starts
    fixed = collect_transitions(puddle, _Zero(puddle.n_u), 1, 0, rng=0, n_steps=2)
    assert fixed.n == 2
    for n_fixed, n_random in ((-1, 2), (2, -1), (0, 0)):
        with pytest.raises(ConfigError, match=rf"^need n_fixed >= 0, n_random >= 0 and at least "
                                              rf"one episode, got {n_fixed}, {n_random}$"):
            collect_transitions(LqTask(), _Push(), n_fixed, n_random)
    from ocskills.learn.value import identity

    ints = identity(np.array([[1, 2]]))
    assert ints.dtype == np.float64 and ints.tolist() == [[1.0, 2.0]]
