"""Exploration (Sec. 3.3.1), refinement (Sec. 3.3.2) and the environment interface of the graph
learner, against their formulas by hand with the same random draws.

Seeds stated per test; closed forms to 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import pytest

from ocskills.core.exceptions import DivergenceError
from ocskills.core.types import FloatArray
from ocskills.learn.graphs import (
    Candidate,
    ExplorationQueue,
    constant_control_laws,
    execute_controls,
    selection_probabilities,
    simulate_model,
    vary_control_law,
)
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld


# -- exploration -----------------------------------------------------------------------------
def test_constant_control_laws_lie_on_the_border_of_the_box() -> None:
    # seed 0: u = c + d / max_i(|d_i| / h_i) with the same normal draws d
    lower, upper = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 4.0, 3.0])
    laws = constant_control_laws(np.random.default_rng(0), lower, upper, 6)
    d = np.random.default_rng(0).standard_normal((6, 3))
    c, h = np.array([0.0, 2.0, 2.5]), np.array([1.0, 2.0, 0.5])
    expected = c + d / np.max(np.abs(d) / h, axis=1, keepdims=True)
    np.testing.assert_allclose(laws, expected, atol=1e-12)
    np.testing.assert_allclose(np.max(np.abs(laws - c) / h, axis=1), 1.0, atol=1e-12)
    # a degenerate box (zero width in one coordinate) gives finite laws at its center there
    flat = constant_control_laws(np.random.default_rng(1), np.array([0.0, -1.0]),
                                 np.array([0.0, 1.0]), 4)
    assert np.all(np.isfinite(flat))
    np.testing.assert_allclose(flat[:, 0], 0.0, atol=1e-12)


def _candidate(parent: int, edge: float, to_goal: float, x: float = 0.0) -> Candidate:
    return Candidate(np.array([x, 0.0]), parent, np.zeros((2, 1)), edge, to_goal)


def test_queue_scores_best_and_exits_by_hand() -> None:
    q = ExplorationQueue()
    assert q.states().shape == (0, 0) and len(q) == 0
    idx, s = q.best(np.zeros(3), 2)
    assert idx.shape == (0,) and idx.dtype == np.int64 and s.shape == (0,)
    # sigma_exp = R^S(parent) + r_hat(edge) + r_hat(to goal)
    q.items += [_candidate(0, -1.0, 5.0, 0.1), _candidate(1, -0.5, 4.0, 0.2),
                _candidate(2, -0.2, 6.0, 0.3), _candidate(1, -1.5, 5.0, 0.4)]
    r_s = np.array([0.0, -0.5, -np.inf])
    np.testing.assert_allclose(q.scores(r_s), [4.0, 3.0, -np.inf, 3.0], atol=1e-12)
    np.testing.assert_array_equal(q.states()[:, 0], [0.1, 0.2, 0.3, 0.4])
    idx, s = q.best(r_s, 3)  # ties keep the queue order; -inf scores are dropped
    np.testing.assert_array_equal(idx, [0, 1, 3])
    np.testing.assert_allclose(s, [4.0, 3.0, 3.0], atol=1e-12)
    idx, _ = q.best(r_s, 10)
    np.testing.assert_array_equal(idx, [0, 1, 3])
    idx, _ = q.best(r_s, 1)
    np.testing.assert_array_equal(idx, [0])
    parents, rho = q.exits(np.array([3, 0]))
    np.testing.assert_array_equal(parents, [1, 0])
    assert parents.dtype == np.int64
    np.testing.assert_allclose(rho, [3.5, 4.0], atol=1e-12)  # edge + to-goal, without R^S
    assert q.pop(1).state[0] == 0.2 and len(q) == 3


# -- refinement ------------------------------------------------------------------------------
def test_selection_probabilities_closed_form() -> None:
    # P ~ exp((sigma - max sigma) / tau) / max(d, 1); -inf scores never selected
    score = np.array([-1.0, -2.0, -np.inf, -1.0, -1.5])
    degree = np.array([0, 2, 1, 1, 3])
    p = selection_probabilities(score, degree, 0.5)
    raw = np.array([1.0, np.exp(-2.0) / 2, 0.0, 1.0, np.exp(-1.0) / 3])
    np.testing.assert_allclose(p, raw / raw.sum(), atol=1e-12)
    assert p[0] == p[3]  # out-degree 0 counts as 1
    np.testing.assert_array_equal(selection_probabilities(np.full(3, -np.inf), degree[:3], 1.0),
                                  np.zeros(3))
    # large negative sums of rewards: shifted by the maximum, no underflow to 0 / 0
    far = selection_probabilities(np.array([-800.0, -801.0]), np.array([1, 1]), 1.0)
    np.testing.assert_allclose(far, [1 / (1 + np.exp(-1.0)), 1 / (1 + np.e)], atol=1e-12)


class _Normals:
    """A stand-in generator whose ``standard_normal`` returns given values in turn."""

    def __init__(self, *values: float | FloatArray) -> None:
        self.values = list(values)
        self.sizes: list[int | None] = []

    def standard_normal(self, size: int | None = None) -> float | FloatArray:
        self.sizes.append(size)
        return self.values.pop(0)


def test_vary_control_law_by_hand() -> None:
    controls = np.array([[0.1, -0.2], [0.3, 0.4], [0.5, 0.6]])
    lower, upper = np.array([-1.0, -0.5]), np.array([1.0, 0.5])
    # eta = log(2) / 0.3: round(3 * 2) = 6 steps (the last control held), eps = (1, -2)
    normals = _Normals(np.log(2.0) / 0.3, np.array([1.0, -2.0]))
    law = vary_control_law(cast(np.random.Generator, normals), controls, 0.2, 0.3, lower, upper,
                           10)
    assert normals.sizes == [None, 2]  # one eta, one eps per control dimension
    base = controls[[0, 1, 2, 2, 2, 2]]
    expected = np.clip(base + 0.2 * np.array([1.0, 0.5]) * np.array([1.0, -2.0]), lower, upper)
    np.testing.assert_allclose(law, expected, atol=1e-12)
    assert law.shape == (6, 2) and law[1, 1] == pytest.approx(0.2, abs=1e-12)
    # clipped to max_steps, and to at least one step
    rng = cast(np.random.Generator, _Normals(10.0, np.zeros(2)))
    assert vary_control_law(rng, controls, 0.2, 0.3, lower, upper, 4).shape == (4, 2)
    rng = cast(np.random.Generator, _Normals(-10.0, np.zeros(2)))
    one = vary_control_law(rng, controls, 0.2, 0.3, lower, upper, 4)
    np.testing.assert_allclose(one, controls[:1], atol=1e-12)
    # a large variation is clipped to the control box
    rng = cast(np.random.Generator, _Normals(0.0, np.array([100.0, -100.0])))
    np.testing.assert_allclose(vary_control_law(rng, controls, 0.2, 0.3, lower, upper, 4),
                               np.tile([1.0, -0.5], (3, 1)), atol=1e-12)


# -- the environment -------------------------------------------------------------------------
@dataclass(eq=False)
class _EventWorld(StaticPuddleWorld):
    """Obstacle-free world with an event cost of 0.25 per step and a NaN state past x = 0.8."""

    def event_cost(self, x: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        return 0.25

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        nxt = super().transition(x, u, t)
        return np.full(2, np.nan) if nxt[0] > 0.8 else nxt


def test_execute_controls_clips_sums_costs_and_stops_at_the_goal() -> None:
    # dt = 0.05 s, speed <= 1: a command of 4 moves 0.05 per step; each step costs
    # dt * time_cost + 0.25 (event); 3 steps from (0.1, 0.1) (exact to 1e-12)
    task = _EventWorld(puddles=())
    controls = np.array([[4.0, 0.0], [4.0, 0.0], [0.0, -4.0]])
    trav = execute_controls(task, np.array([0.1, 0.1]), controls)
    np.testing.assert_allclose(trav.final_state, [0.2, 0.05], atol=1e-12)
    assert trav.reward == pytest.approx(-3 * (0.05 + 0.25), abs=1e-12)
    assert trav.time == pytest.approx(0.15, abs=1e-12) and not trav.terminated
    # the goal disc (0.9, 0.9), radius 0.06: entered after 2 of 5 steps, the rest not run
    goal = make_task("puddle-static", puddles=())
    trav = execute_controls(goal, np.array([0.8, 0.8]), np.full((5, 2), 1.0))
    assert trav.terminated and trav.time == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(trav.final_state, [0.9, 0.9], atol=1e-12)
    assert trav.reward == pytest.approx(-0.1, abs=1e-12)
    with pytest.raises(DivergenceError,
                       match=r"^'puddle-static' produced a non-finite state at step 2$"):
        execute_controls(task, np.array([0.7, 0.5]), np.full((4, 2), 1.0))
    # the approximate model: the same clipped commands, no walls
    x = simulate_model(goal, np.array([0.95, 0.5]), np.array([[3.0, -3.0], [1.0, 0.0]]))
    np.testing.assert_allclose(x, [1.05, 0.45], atol=1e-12)
