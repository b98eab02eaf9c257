r"""An exact per-template value model on finite data: ``Q^p(s, w)`` as the mean target per pair.

For data with finitely many distinct states and parameters, ``Q(s, w)`` is the mean of the
targets observed at ``(s, w)`` (the exact regression of a deterministic SMDP,
:class:`~ocskills.learn.regression.TabularRegressor` on ``[s, w]``) and
``V(s) = max_w Q(s, w)`` over the parameters seen at ``s``; a state without data has
``V = -inf`` (the template was never tried there).
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.regression.tabular import TablePredictor, TabularRegressor


class TabularValue:
    """Table of ``Q(s, w)`` over the distinct states and parameters of the data."""

    def __init__(self) -> None:
        self._table: TablePredictor | None = None
        self._n_s = 0

    def fit(self, states: FloatArray, actions: FloatArray, targets: FloatArray) -> None:
        """``Q(s, w)`` = mean target per distinct pair of states (N, n) and actions (N, k)."""
        s = check_array("states", states, (None, None))
        a = check_array("actions", actions, (s.shape[0], None))
        self._table = TabularRegressor().fit(np.hstack([s, a]), targets)
        self._n_s = s.shape[1]

    def greedy(self, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``V(s) = max_w Q(s, w)`` (M,) and the maximizing ``w`` (M, k) (NaN rows without data).

        Raises
        ------
        ConfigError
            Before :meth:`fit`.
        """
        if self._table is None:
            raise ConfigError("the tabular value model has no data: fit it first")
        s = check_array("states", states, (None, self._n_s))
        keys, q = self._table.keys, self._table.values
        values = np.full(s.shape[0], -np.inf)
        params = np.full((s.shape[0], keys.shape[1] - self._n_s), np.nan)
        for i, si in enumerate(s):
            rows = np.flatnonzero(np.all(keys[:, : self._n_s] == si, axis=1))
            if rows.size:
                best = rows[int(np.argmax(q[rows]))]
                values[i], params[i] = q[best], keys[best, self._n_s:]
        return values, params
