r"""Sum of trajectory costs, e.g. a via-point cost plus the limit penalties ``c_p`` of eq. (8.2).

.. math:: J(X, U) = \sum_k J_k(X, U), \qquad \nabla^2 J = \sum_k \nabla^2 J_k .
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ocskills.control.costs.base import CostBase
from ocskills.control.costs.trajectory_cost import QuadraticModel, TrajectoryCost
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray


class SumCost(CostBase):
    """``J = J_1 + ... + J_K`` (a TrajectoryCost); all terms must share the horizon.

    Raises
    ------
    ConfigError
        No terms, a term that is not a TrajectoryCost, or differing horizons.
    """

    def __init__(self, *costs: TrajectoryCost) -> None:
        if not costs:
            raise ConfigError("SumCost needs at least one cost")
        for i, c in enumerate(costs):
            if not isinstance(c, TrajectoryCost):
                raise ConfigError(
                    f"term {i} ({type(c).__name__}) is not a TrajectoryCost (needs horizon, "
                    "values, total, quadratize)"
                )
        horizons = [int(c.horizon) for c in costs]
        if len(set(horizons)) != 1:
            raise ConfigError(f"all terms of a SumCost need the same horizon, got {horizons}")
        self.costs = tuple(costs)
        self._T = horizons[0]

    def values(self, X: Any, U: Any) -> FloatArray:
        """Per-step sums, shape (T + 1,)."""
        return np.sum([np.asarray(c.values(X, U), dtype=np.float64) for c in self.costs], axis=0)

    def quadratize(self, X: Any, U: Any) -> QuadraticModel:
        """Sum of the terms' models."""
        models = [c.quadratize(X, U) for c in self.costs]
        fields = []
        for name in QuadraticModel._fields:
            parts = [np.asarray(getattr(m, name), dtype=np.float64) for m in models]
            for i, p in enumerate(parts[1:], start=1):
                if p.shape != parts[0].shape:
                    raise ShapeError(f"term {i} model {name}", parts[0].shape, p.shape)
            fields.append(np.sum(parts, axis=0))
        return QuadraticModel(*fields)
