"""FittedQIteration's constructor on a minimal subclass: its defaults (gamma = 0.99, L = 50),
the seed, and its messages in full (mutation-test survivors, issue 16)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError
from ocskills.learn.value.fqi import FittedQIteration
from ocskills.learn.value.history import Transitions


class Minimal(FittedQIteration):
    """The least FQI learner: Q_{k+1}(s'_i) = its targets, no policy."""

    def iterate(self, data: Transitions, targets: np.ndarray) -> np.ndarray:
        return targets

    def improve(self, data: Transitions) -> None:
        return None

    def policy(self, observe: object, explore: bool) -> None:  # type: ignore[override]
        return None


def test_base_defaults_and_seed() -> None:
    """gamma = 0.99 and L = 50 by default; seed=4 gives the draws of default_rng(4) (exact)."""
    learner = Minimal(1, [-1.0], [1.0], seed=4)
    assert (learner.gamma, learner.iterations) == (0.99, 50)
    np.testing.assert_array_equal(learner.rng.integers(2**62, size=3),
                                  np.random.default_rng(4).integers(2**62, size=3))


def test_base_messages_in_full() -> None:
    """L = 0 and an empty action box are refused, the box named 'action'."""
    with pytest.raises(ConfigError, match=r"^FQI needs iterations L >= 1, got 0$"):
        Minimal(1, [-1.0], [1.0], iterations=0)
    with pytest.raises(BoundsError, match=r"^action: lower bound 1 > upper bound -1 at index 0; "
                                          r"each lower bound must not exceed its upper bound$"):
        Minimal(1, [1.0], [-1.0])
