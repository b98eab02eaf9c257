"""The graph agent's training loop and refinement step on hand-built graphs (thesis Sec. 3.3.2).

``train``'s bookkeeping is checked with stand-in episodes (each advances the training time by a
given binary-exact amount), so its stopping rule, its return value, the refinement schedule and
the "no progress" guard are counted exactly. ``refine`` runs with a scripted random generator:
which node is drawn and the variation draws ``eta``, ``eps`` are fixed, so the inserted node is
known in closed form (exact to 1e-12). Seed 0 for the agent's own generator.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import SolverError
from ocskills.learn.graphs import GOAL, START, AsgConfig, GraphAgent
from ocskills.learn.graphs.agent import Episode
from ocskills.learn.graphs.exploration import Candidate
from ocskills.learn.graphs.refinement import selection_probabilities
from ocskills.tasks import make_task


def _agent(max_steps: int = 1000, **cfg: Any) -> GraphAgent:
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt, max_steps),
                       AsgConfig(**cfg), rng=0)
    agent.queue.items.clear()
    agent._dirty = True
    return agent


def _scripted_episodes(
    monkeypatch: pytest.MonkeyPatch, agent: GraphAgent, steps: list[float],
    refine_from: int | None = None,
) -> tuple[list[int], list[int]]:
    """Stand-ins for ``run_episode``/``_update_phase``/``refine``: episode ``k`` advances the
    training time by ``steps[k]`` (0 after the list); from episode ``refine_from`` on the phase
    is "refine". Returns the episode numbers at which ``run_episode`` and ``refine`` ran."""
    runs: list[int] = []
    refines: list[int] = []
    it: Iterator[float] = iter(steps)

    def run_episode(greedy: bool = False) -> Episode:
        dt = next(it, 0.0)
        agent.training_time += dt
        ep = Episode(-dt, dt, False, agent.training_time)
        agent.episodes.append(ep)
        runs.append(len(agent.episodes))
        return ep

    def update_phase() -> None:
        if refine_from is not None and len(agent.episodes) >= refine_from:
            agent.phase = "refine"

    def refine() -> int:
        refines.append(len(agent.episodes))
        return 0

    monkeypatch.setattr(agent, "run_episode", run_episode)
    monkeypatch.setattr(agent, "_update_phase", update_phase)
    monkeypatch.setattr(agent, "refine", refine)
    return runs, refines


def test_train_stops_when_the_training_time_reaches_the_bound_and_returns_its_episodes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    agent = _agent()
    runs, _ = _scripted_episodes(monkeypatch, agent, [0.25] * 20)
    new = agent.train(1.0)  # 4 episodes reach exactly 1.0 s: no fifth
    assert runs == [1, 2, 3, 4] and agent.training_time == 1.0
    assert new == agent.episodes and len(new) == 4
    more = agent.train(1.5, max_episodes=1)  # continues, bounded by max_episodes
    assert more == agent.episodes[4:] and len(more) == 1 and agent.training_time == 1.25
    assert agent.train(1.0) == []  # already past the bound


def test_refinement_every_k_episodes_only_in_the_refinement_phase(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # refine_every = 3; the phase is "refine" from episode 4 on: refinement after episodes 6, 9
    agent = _agent(refine_every=3)
    _, refines = _scripted_episodes(monkeypatch, agent, [0.25] * 9, refine_from=4)
    agent.train(9 * 0.25)
    assert refines == [6, 9]


def test_no_progress_is_an_error_after_resolution_levels_plus_3_idle_episodes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # resolution_levels = 2: 4 idle episodes are tolerated, a step resets the count, and the
    # 5th idle episode in a row raises (episode 4 + 1 + 5 = 10)
    agent = _agent(resolution_levels=2)
    runs, _ = _scripted_episodes(monkeypatch, agent, [0.0] * 4 + [0.25] + [0.0] * 20)
    with pytest.raises(SolverError, match=r"^no progress: 5 episodes without any action from "
                       r"the start \(graph of 2 nodes, phase 'explore'\)$"):
        agent.train(10.0, max_episodes=30)
    assert len(runs) == 10


class ScriptedRng:
    """A stand-in generator: ``choice`` returns the scripted nodes (and records ``p``),
    ``standard_normal`` the scripted values (a vector of one value for ``size``)."""

    def __init__(self, choices: list[int], normals: list[float]) -> None:
        self.choices, self.normals = list(choices), list(normals)
        self.p: list[np.ndarray] = []

    def choice(self, n: int, p: np.ndarray | None = None) -> int:
        assert p is not None and p.shape == (n,)
        self.p.append(np.array(p))
        return self.choices.pop(0)

    def standard_normal(self, size: int | None = None) -> float | np.ndarray:
        v = self.normals.pop(0)
        return v if size is None else np.full(size, v)


def _refine_graph(max_steps: int = 1000, **cfg: Any) -> tuple[GraphAgent, int]:
    """x^S = (0.1, 0.1) -> a = (0.2, 0.1) (2 steps of u = (1, 0), edge 0) -> x^G (predicted,
    16 steps of u = (0.875, 1))."""
    agent = _agent(max_steps, **cfg)
    g = agent.graph
    a = g.add_node(np.array([0.2, 0.1]))
    g.add_edge(START, a, 0.1, -0.1, 0.1)
    g.add_edge(a, GOAL, 0.8, -0.8, 0.1)
    agent.phase = "refine"
    return agent, a


def test_refine_varies_the_best_edge_and_inserts_the_simulated_state() -> None:
    # nodes_per_refinement = 3, drawn: x^G (no action: skipped), x^S, a. Every node lies on the
    # one path, so sigma_opt = -0.9 + 10 everywhere and P = 1 / max(d, 1) = 1/3 each.
    # x^S: its edge 0 (to a); eta = 1 with s_t = log 8 asks for 16 steps, capped at 4 n = 8:
    # x = (0.1 + 8 * 0.05, 0.1); s_u = 0 leaves the controls.
    # a: its edge to x^G with eta = 0 ends in the goal region: not inserted (Sec. 3.3.2)
    agent, a = _refine_graph(nodes_per_refinement=3, control_variation=0.0,
                             time_variation=math.log(8.0))
    rng = ScriptedRng([GOAL, START, a], [1.0, 0.5, 0.0, 0.5])
    agent.rng = rng  # type: ignore[assignment]
    g = agent.graph
    degree = g.out_degree()
    assert agent.refine() == 1
    assert g.n_nodes == 4
    np.testing.assert_allclose(g.states[3], [0.5, 0.1], atol=1e-12)
    expected_p = selection_probabilities(np.full(3, 9.1), degree, 1.0)
    np.testing.assert_allclose(expected_p, 1 / 3, atol=1e-12)
    assert len(rng.p) == 3
    for p in rng.p:
        np.testing.assert_allclose(p, expected_p, atol=1e-12)
    assert g.n_edges == 2  # no node within connect_radius 0.2 of it (a lies 0.3 away)


def test_refine_counts_the_inserted_nodes_after_a_rejection() -> None:
    # x^S three times: eps = 0 ends on a (rejected), eps = 1: u = (2, 1) clipped to (1, 1),
    # (0.2, 0.2); eps = -1: u = (0, -1), (0.1, 0.0) on the border of the square (kept)
    agent, a = _refine_graph(nodes_per_refinement=3, control_variation=1.0, time_variation=2.0)
    agent.rng = ScriptedRng([START] * 3, [0.0, 0.0, 0.0, 1.0, 0.0, -1.0])  # type: ignore[assignment]
    g = agent.graph
    assert agent.refine() == 2 and g.n_nodes == 5
    np.testing.assert_allclose(g.states[3], [0.2, 0.2], atol=1e-12)
    np.testing.assert_array_equal(g.states[4], [0.1, 0.0])


def test_refine_goes_on_after_a_node_whose_best_edge_has_no_plan() -> None:
    # the controller plans at most 8 steps: a's edge to x^G (16) has none, x^S's (2) has
    agent, a = _refine_graph(max_steps=8, nodes_per_refinement=2, control_variation=1.0,
                             time_variation=2.0)
    agent.rng = ScriptedRng([a, START], [0.0, 1.0])  # type: ignore[assignment]
    assert agent.refine() == 1
    np.testing.assert_allclose(agent.graph.states[3], [0.2, 0.2], atol=1e-12)


def test_refine_keeps_a_state_on_the_upper_border_and_at_refine_theta() -> None:
    # x^S -> i = (0.9, 0.5) -> x^G (8 steps of u = (0, 1)); eta = log(1/4) / 2 with s_t = 2:
    # 2 steps; eps = 1: u = (1, 2) clipped to (1, 1): x = (1.0, 0.6) exactly on the border.
    # refine_theta is set to its distance from i: at the threshold the state is kept
    i_state = np.array([0.9, 0.5])
    x = i_state + 0.05 * np.ones(2) + 0.05 * np.ones(2)  # the model's two Euler steps
    assert x[0] == 1.0
    theta = float(np.linalg.norm(x - i_state))
    agent = _agent(nodes_per_refinement=1, control_variation=1.0, time_variation=2.0,
                   refine_theta=theta)
    g = agent.graph
    i = g.add_node(i_state)
    g.add_edge(START, i, 0.8, -0.8, 0.1)
    g.add_edge(i, GOAL, 0.4, -0.4, 0.1)
    agent.phase = "refine"
    agent.rng = ScriptedRng([i], [math.log(0.25) / 2.0, 1.0])  # type: ignore[assignment]
    assert agent.refine() == 1
    np.testing.assert_array_equal(g.states[3], x)


@pytest.mark.parametrize(
    ("node", "eta", "eps", "expected"),
    [(START, 0.0, 0.0, None),  # 2 steps of u = (1, 0): back onto a (distance 0 < refine_theta)
     (START, math.log(4.0) / 2.0, -2.0, None),  # 8 steps of u = (-1, -1): (-0.3, -0.3) < 0
     ("a", math.log(4.0) / 2.0, 0.0, None),  # 64 steps towards x^G: beyond the unit square
     ("a", 0.0, -0.03, None),  # u = (0.845, 0.97): (0.876, 0.876), in the goal disc, 0.034
                               # from x^G (beyond refine_theta 0.03): rejected as terminal
     (START, 0.0, 1.0, (0.2, 0.2))],  # u = (2, 1) clipped to (1, 1): kept, 0.1 from a
)
def test_refine_rejects_states_outside_the_bounds_in_the_goal_or_near_a_node(
    node: int | str, eta: float, eps: float, expected: tuple[float, float] | None,
) -> None:
    # s_t = 2, s_u = 1 (the control box has half width 1); one node per refinement
    agent, a = _refine_graph(nodes_per_refinement=1, control_variation=1.0, time_variation=2.0)
    agent.rng = ScriptedRng([a if node == "a" else int(node)],  # type: ignore[assignment]
                            [eta, eps])
    g = agent.graph
    assert agent.refine() == (0 if expected is None else 1)
    assert g.n_nodes == (3 if expected is None else 4)
    if expected is not None:
        np.testing.assert_allclose(g.states[3], expected, atol=1e-12)


def test_refine_without_a_path_to_the_goal_selects_nothing() -> None:
    agent = _agent()
    agent.phase = "refine"
    agent.rng = ScriptedRng([], [])  # type: ignore[assignment]  # any draw would fail
    assert agent.refine() == 0 and agent.graph.n_nodes == 2


def _with_path(agent: GraphAgent, reward: float = -0.75) -> int:
    """An experienced edge x^S -> x^G: best path value ``reward + r^goal`` (gamma = 1)."""
    e = agent.graph.add_edge(START, GOAL, -reward, reward, 0.1)
    agent.graph.set_experienced(e, reward, -reward)
    agent.goal_reached = True
    agent._dirty = True
    return e


def _candidate(agent: GraphAgent, parent: int, edge: float, to_goal: float,
               x: tuple[float, float] = (0.5, 0.2)) -> None:
    agent.queue.items.append(Candidate(np.array(x), parent, np.zeros((2, 2)), edge, to_goal))
    agent._dirty = True


def test_exploration_ends_once_no_candidate_scores_above_the_best_path() -> None:
    # best path 9.25 (binary exact); a candidate of x^S scoring 9.5 keeps the exploration, one
    # of exactly 9.25 does not (Sec. 3.3.1: "no candidate scores above the best known path")
    agent = _agent()
    _with_path(agent)
    _candidate(agent, START, -0.25, 9.75)
    agent.training_time = 3.0
    agent._update_phase()
    assert agent.phase == "explore" and agent.exploration_end is None and agent.level == 0
    agent.queue.items.clear()
    _candidate(agent, START, -0.25, 9.5)
    agent._update_phase()
    assert agent.phase == "refine" and agent.exploration_end == 3.0


def test_the_refinement_phase_replans_without_exploration_edges() -> None:
    # node n (reached from x^S, no path on) has a candidate worth 2 < 9.25: while exploring its
    # action is that exploration edge (-2); in the refinement phase it has none (-1)
    agent = _agent()
    _with_path(agent)
    n = agent.graph.add_node(np.array([0.3, 0.1]))
    agent.graph.add_edge(START, n, 0.25, -0.25, 0.1)
    _candidate(agent, n, -0.5, 2.75)
    assert agent.plan().action[n] == -2
    agent._update_phase()
    assert agent.phase == "refine"
    assert agent.plan().action[n] == -1
    np.testing.assert_array_equal(agent.plan().values, agent._real.values)  # type: ignore[union-attr]


def test_a_refining_agent_with_a_path_stays_refining() -> None:
    agent = _agent()
    _with_path(agent)
    agent.phase = "refine"
    agent._update_phase()
    assert agent.phase == "refine" and agent.level == 0


def test_a_finer_resolution_when_the_queue_runs_dry() -> None:
    # no path and no candidate: level 1, its start time, and new candidates of every visited
    # node with half the steps (successor_steps 4 // 2) and theta_min / 2
    agent = _agent()
    agent.training_time = 2.5
    agent._update_phase()
    assert agent.level == 1 and agent._level_since == 2.5 and agent.phase == "explore"
    assert agent.theta == 0.04 and agent._steps() == 2
    assert len(agent.queue) > 0
    assert all(c.parent == START and c.controls.shape == (2, 2) for c in agent.queue.items)


@pytest.mark.parametrize(("elapsed", "finer"), [(5.0, False), (5.0 + 2.0**-10, True)])
def test_a_finer_resolution_after_resolution_time(elapsed: float, finer: bool) -> None:
    # a reachable candidate, no path: the resolution changes only once training_time minus the
    # level's start exceeds resolution_time = 5 (at 8 + 5 exactly it does not)
    agent = _agent(resolution_time=5.0)
    agent.level, agent._level_since = 0, 8.0
    agent.training_time = 8.0 + elapsed
    _candidate(agent, START, -0.25, 1.0)
    agent._update_phase()
    assert agent.level == (1 if finer else 0)


def test_the_first_resolution_starts_at_time_zero() -> None:
    agent = _agent(resolution_time=5.0)
    _candidate(agent, START, -0.25, 1.0)
    agent.training_time = 5.5
    agent._update_phase()
    assert agent.level == 1 and agent._level_since == 5.5


def test_unreachable_goal_at_the_finest_resolution() -> None:
    agent = _agent(resolution_levels=1)
    agent._update_phase()
    assert agent.level == 1
    agent.queue.items.clear()
    with pytest.raises(SolverError, match=r"^goal unreachable: the exploration of 2 nodes found "
                       r"no path to the goal at the finest resolution \(theta_min = 0\.04\)$"):
        agent._update_phase()
    _candidate(agent, START, -0.25, 1.0)  # a reachable candidate: keep exploring
    agent._update_phase()
    assert agent.level == 1 and agent.phase == "explore"


def test_a_predicted_path_keeps_the_finest_resolution_exploring() -> None:
    # level 2 of 2 after two finer resolutions; a predicted path (never traversed, the goal
    # not reached) and no candidate: no error, the agent keeps trying the predicted edges
    agent = _agent(resolution_levels=2)
    agent._update_phase()
    agent.queue.items.clear()
    agent._update_phase()
    assert agent.level == 2 and agent.theta == 0.02
    agent.queue.items.clear()
    agent.graph.add_edge(START, GOAL, 0.8, -0.8, 0.1)
    agent._dirty = True
    agent._update_phase()
    assert agent.level == 2 and agent.phase == "explore" and not agent.goal_reached
