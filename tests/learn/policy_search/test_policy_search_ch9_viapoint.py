"""The ch. 9 episode-based searches on the thesis' via-point task (ch. 8.3.1), tiny budget.

Open-loop policy: ``theta`` holds 5 piecewise-constant accelerations (10 steps each), evaluated
noise-free through ``task_episode_cost`` and ``AveragedEvaluator``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    CEM,
    PGPE,
    AveragedEvaluator,
    BoxSpace,
    EpisodeBasedSearch,
    optimize,
    task_episode_cost,
)
from ocskills.tasks import make_task

N_SEG = 5
SPACE = BoxSpace.uniform(N_SEG, -200.0, 200.0, prefix="u")

SEARCHES: dict[str, tuple[Callable[[], EpisodeBasedSearch], float]] = {
    # (search, bound on cost(mean) / cost(center) after 400 episodes; measured 0.39 and 0.09)
    "pgpe": (lambda: PGPE(SPACE, exploration_rate=0.1, n_pairs=5, learning_rate_mean=0.5,
                          seed=0), 0.5),
    "cem": (lambda: CEM(SPACE, exploration_rate=0.1, popsize=20, elite_fraction=0.3,
                        smoothing=0.7, seed=0), 0.1),
}


@pytest.mark.parametrize("name", sorted(SEARCHES))
def test_ch9_search_improves_the_viapoint_movement(name: str) -> None:
    """400 noise-free episodes (seed 0) lower the mean's cost below the stated fraction."""
    task = make_task("viapoint-1d")
    steps = task.horizon // N_SEG

    def controls(theta: FloatArray) -> FloatArray:
        return np.repeat(theta, steps)[:, None]

    cost = task_episode_cost(task, controls, noise=False)
    ev = AveragedEvaluator(cost, space=SPACE, seed=0)
    make, bound = SEARCHES[name]
    c0 = float(AveragedEvaluator(cost, space=SPACE, seed=0).costs(SPACE.center[None])[0])
    res = optimize(make(), ev, n_episodes=400)
    c1 = float(AveragedEvaluator(cost, space=SPACE, seed=0).costs(res.mean[None])[0])
    assert c1 < bound * c0
