"""Reinforcement learning with local controllers on adaptive state graphs (thesis ch. 3)."""

from ocskills.learn.graphs.agent import Episode, GraphAgent, default_goal
from ocskills.learn.graphs.config import AsgConfig
from ocskills.learn.graphs.environment import Traversal, execute_controls, simulate_model
from ocskills.learn.graphs.exploration import Candidate, ExplorationQueue, constant_control_laws
from ocskills.learn.graphs.fixed_graph import (
    FIXED_PHASE,
    EdgeOutcomes,
    FixedGraphAgent,
    edge_outcomes,
    greedy_return,
    optimal_return,
)
from ocskills.learn.graphs.refinement import selection_probabilities, vary_control_law
from ocskills.learn.graphs.reward_prediction import (
    PredictionConfig,
    predict_new_edge,
    propagate_experience,
    time_similarity,
)
from ocskills.learn.graphs.state_graph import GOAL, START, StateGraph
from ocskills.learn.graphs.value_iteration import ValueResult, value_iteration

__all__ = [
    "FIXED_PHASE",
    "GOAL",
    "START",
    "AsgConfig",
    "Candidate",
    "EdgeOutcomes",
    "Episode",
    "ExplorationQueue",
    "FixedGraphAgent",
    "GraphAgent",
    "PredictionConfig",
    "StateGraph",
    "Traversal",
    "ValueResult",
    "constant_control_laws",
    "default_goal",
    "edge_outcomes",
    "execute_controls",
    "greedy_return",
    "optimal_return",
    "predict_new_edge",
    "propagate_experience",
    "selection_probabilities",
    "simulate_model",
    "time_similarity",
    "vary_control_law",
    "value_iteration",
]
