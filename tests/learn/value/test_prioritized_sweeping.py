"""Prioritized sweeping (Moore & Atkeson, 1993): exact values on small grid MDPs."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.value.prioritized_sweeping import (
    Grid,
    GridAgent,
    PrioritizedSweeping,
    grid_actions,
)
from ocskills.tasks import make_task

N = 4  # 4 x 4 grid, goal in the corner (3, 3), moves up/down/left/right cost 1
MOVES = ((0, 1), (0, -1), (1, 0), (-1, 0))
GOAL = N * N - 1


def _step(s: int, a: int) -> int:
    r, c = divmod(s, N)
    dr, dc = MOVES[a]
    return min(max(r + dr, 0), N - 1) * N + min(max(c + dc, 0), N - 1)


def _exact(gamma: float, p_move: float) -> np.ndarray:
    v = np.zeros(N * N)
    for _ in range(10_000):  # independent value iteration on the true model, to round-off
        new = np.array([0.0 if s == GOAL else max(
            -1.0 + gamma * (p_move * (0.0 if _step(s, a) == GOAL else v[_step(s, a)])
                            + (1 - p_move) * v[s]) for a in range(4)) for s in range(N * N)])
        if np.max(np.abs(new - v)) < 1e-14:
            break
        v = new
    return v


def _feed(ps: PrioritizedSweeping, moved: int, stayed: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    pairs = [(s, a) for s in range(N * N - 1) for a in range(4)]
    for k in rng.permutation(len(pairs)):
        s, a = pairs[k]
        s2 = _step(s, a)
        outcomes = [None if s2 == GOAL else s2] * moved + [s] * stayed
        for o in rng.permutation(len(outcomes)):
            ps.observe(s, a, -1.0, outcomes[o])


@pytest.mark.parametrize("gamma", [0.9, 1.0])
def test_deterministic_grid_values_are_exact(gamma: float) -> None:
    ps = PrioritizedSweeping(N * N, 4, gamma=gamma, n_backups=5, theta=1e-12)
    _feed(ps, 1, 0, seed=0)
    ps.sweep(10**6)
    r, c = np.divmod(np.arange(N * N), N)
    d = (N - 1 - r) + (N - 1 - c)
    exact = -d.astype(float) if gamma == 1.0 else -(1 - gamma**d) / (1 - gamma)
    # the learned model is the true one; values agree to the priority threshold
    np.testing.assert_allclose(ps.values[:-1], exact[:-1], atol=1e-9)
    np.testing.assert_allclose(ps.values[:-1], _exact(gamma, 1.0)[:-1], atol=1e-9)


def test_stochastic_grid_values_are_exact_for_the_learned_frequencies() -> None:
    # each action moves with frequency 3/4 and stays with 1/4: P_hat equals the true model
    ps = PrioritizedSweeping(N * N, 4, gamma=0.95, n_backups=20, theta=1e-12)
    _feed(ps, 3, 1, seed=1)
    ps.sweep(10**6)
    np.testing.assert_allclose(ps.values[:-1], _exact(0.95, 0.75)[:-1], atol=1e-8)


def test_untried_actions_are_optimistic() -> None:
    ps = PrioritizedSweeping(3, 2, optimistic_value=0.0)
    ps.observe(0, 0, -1.0, 1)
    q = ps.q_values(0)
    assert q[1] == 0.0 and q[0] == pytest.approx(-1.0 + 0.99 * 0.0)


def test_grid_and_actions() -> None:
    g = Grid(np.zeros(2), np.ones(2), (10, 5))
    assert g.n_cells == 50
    assert g.index(np.array([0.0, 0.0])) == 0
    assert g.index(np.array([1.0, 1.0])) == 49  # the upper border belongs to the last cell
    assert g.index(np.array([0.25, 0.5])) == 2 * 5 + 2
    acts = grid_actions(-np.ones(2), np.ones(2))
    assert acts.shape == (8, 2) and not np.any(np.all(acts == 0, axis=1))
    with pytest.raises(ConfigError, match=">= 1"):
        Grid(np.zeros(2), np.ones(2), (0, 5))
    with pytest.raises(ConfigError,
                       match=r"grid box must be finite and non-empty, got \[\[0\. 0\.\], \[0\."):
        Grid(np.zeros(2), np.zeros(2), (3, 3))


def test_grid_agent_learns_a_path_on_a_free_puddle_world() -> None:
    task = make_task("puddle-static", puddles=())
    agent = GridAgent(task, Grid(np.zeros(2), np.ones(2), (10, 10)),
                      grid_actions(*task.control_bounds), action_steps=2, rng=0)
    agent.train(200.0)
    ret, reached = agent.evaluate()
    assert reached and ret > -2.0  # optimal about -0.8 (diagonal at full speed)
