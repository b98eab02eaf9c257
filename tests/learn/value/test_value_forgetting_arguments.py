"""Local forgetting (ch. 4.4): the ``4 max_newer + 1`` nearest samples, the boundaries, messages.

``keep_mask`` counts the newer samples among the ``k = 4 max_newer + 1`` nearest of each sample
(itself included); two 1-D layouts by hand show that exactly ``k`` are looked at: with 4 older
samples nearer than the newer one the newer one is not seen (kept), with 3 it is (removed).
Deterministic; exact comparisons of boolean masks.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.value.forgetting import keep_mask


def test_exactly_four_max_newer_plus_one_neighbours_are_counted() -> None:
    # sample 4 at 0 has 4 older samples at 0.01 .. 0.04 and the newer sample 5 at 0.4: its 5
    # nearest (itself and the 4 older) hold no newer one, so it stays although sample 5 is
    # within the radius 0.5; the older four each see a newer one and go
    four_older = np.array([[0.01], [0.02], [0.03], [0.04], [0.0], [0.4]])
    np.testing.assert_array_equal(keep_mask(four_older, 1, 0.5), [False] * 4 + [True] * 2)
    # with 3 older samples (0.01, 0.03, 0.06) the 5 nearest of sample 3 include sample 5: gone;
    # sample 2 (at 0.06) sees only older samples among 3 nearest but the newer 3 among 5
    three_older = np.array([[0.01], [0.03], [0.06], [0.0], [0.4]])
    np.testing.assert_array_equal(keep_mask(three_older, 1, 0.5), [False] * 4 + [True])


def test_boundaries_dtype_and_messages() -> None:
    # max_newer = 1: a sample with one newer neighbour goes (the smallest valid count)
    np.testing.assert_array_equal(keep_mask(np.zeros((3, 1)), 1, 0.1), [False, False, True])
    short = keep_mask(np.zeros((2, 2)), 2, 0.1)  # N <= max_newer: everything kept
    assert short.dtype == np.bool_ and short.tolist() == [True, True]
    assert keep_mask(np.zeros((4, 1)), 2, 0.1).dtype == np.bool_
    np.testing.assert_array_equal(keep_mask(np.zeros((4, 1)), 2, 1e-6), [False, False, True,
                                                                             True])
    for max_newer, radius in ((0, 0.5), (1, 0.0), (1, -1.0), (1, float("inf")),
                              (1, float("nan"))):
        with pytest.raises(ConfigError, match=rf"^forgetting needs max_newer >= 1 and radius > 0, "
                                              rf"got {max_newer}, {radius}$"):
            keep_mask(np.zeros((3, 1)), max_newer, radius)
