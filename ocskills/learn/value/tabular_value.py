r"""An exact per-template value model on finite data: ``Q^p(s, w)`` as the mean target per pair.

For data with finitely many distinct states and parameters, ``Q(s, w)`` is the mean of the
targets observed at ``(s, w)`` (the exact regression of a deterministic SMDP) and
``V(s) = max_w Q(s, w)`` over the parameters seen at ``s``; a state without data has
``V = -inf`` (the template was never tried there).
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

Key = tuple[float, ...]


def _key(row: FloatArray, decimals: int) -> Key:
    return tuple(float(v) for v in np.round(row, decimals))


class TabularValue:
    """Table of ``Q(s, w)`` over the distinct (rounded) states and parameters of the data.

    Parameters
    ----------
    decimals : int
        States and parameters are compared after rounding to this many decimals.
    """

    def __init__(self, decimals: int = 9) -> None:
        self.decimals = int(decimals)
        self._table: dict[Key, dict[Key, float]] = {}

    @property
    def fitted(self) -> bool:
        """Whether the table holds data."""
        return bool(self._table)

    def fit(self, states: FloatArray, actions: FloatArray, targets: FloatArray) -> None:
        """``Q(s, w)`` = mean target per distinct pair of states (N, n) and actions (N, k)."""
        s = check_array("states", states, (None, None))
        a = check_array("actions", actions, (s.shape[0], None))
        y = check_array("targets", targets, (s.shape[0],))
        sums: dict[Key, dict[Key, list[float]]] = defaultdict(lambda: defaultdict(list))
        for si, ai, yi in zip(s, a, y, strict=True):
            sums[_key(si, self.decimals)][_key(ai, self.decimals)].append(float(yi))
        self._table = {
            sk: {ak: float(np.mean(v)) for ak, v in row.items()} for sk, row in sums.items()
        }

    def greedy(self, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``V(s) = max_w Q(s, w)`` (M,) and the maximizing ``w`` (M, k) (NaN rows without data).

        Raises
        ------
        ConfigError
            Before :meth:`fit`.
        """
        if not self._table:
            raise ConfigError("the tabular value model has no data: fit it first")
        s = check_array("states", states, (None, None))
        k = len(next(iter(next(iter(self._table.values())))))
        values = np.full(s.shape[0], -np.inf)
        params = np.full((s.shape[0], k), np.nan)
        for i, si in enumerate(s):
            row = self._table.get(_key(si, self.decimals))
            if row:
                best = max(row, key=row.__getitem__)
                values[i], params[i] = row[best], best
        return values, params
