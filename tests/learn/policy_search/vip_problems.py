"""Random I-projection problems of VIP (ch. 10) for the tests of ``contextual/vip*``."""

from __future__ import annotations

import numpy as np

from ocskills.learn.policy_search.contextual.vip_projection import (
    ProjectionParams,
    ProjectionProblem,
)


def random_projection_problem(seed: int, b: int, n: int, d: int, j: int, log_scale: float
                              ) -> tuple[ProjectionProblem, ProjectionParams]:
    """``b`` situations, ``n`` samples in ``d`` dimensions, ``j`` components, random parameters.

    Log targets ``max(log_scale N(0, 1), -10)``; weights ``1e4`` on the first ``d - 2`` and
    ``1e-3`` on the last two dimensions; covariances ``A A^T / d + 0.1 I``.
    """
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(b, j, d, d))
    covs = a @ np.swapaxes(a, 2, 3) / d + 0.1 * np.eye(d)
    problem = ProjectionProblem(rng.uniform(size=(n, d)),
                                np.maximum(log_scale * rng.normal(size=(b, n)), -10.0),
                                rng.uniform(size=(b, d)),
                                np.array([1e4] * (d - 2) + [1e-3, 1e-3]), covs, 1e-9)
    params = ProjectionParams(rng.normal(size=(b, n)), rng.normal(size=b), rng.normal(size=b),
                              rng.normal(size=(b, d)), rng.normal(size=(b, j)))
    return problem, params
