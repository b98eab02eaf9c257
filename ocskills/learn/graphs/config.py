"""Options of RL with adaptive state graphs (thesis ch. 3)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ocskills.core.exceptions import ConfigError
from ocskills.learn.graphs.reward_prediction import PredictionConfig
from ocskills.learn.graphs.state_graph import EXPERIENCE_UPDATES
from ocskills.tasks.options import check_nonnegative, check_positive, check_steps

DISCOUNT_MODES = ("edge", "time")
GREEDY_EDGES = ("all", "experienced")


@dataclass(frozen=True)
class AsgConfig:
    """Options of :class:`~ocskills.learn.graphs.agent.GraphAgent`.

    Attributes
    ----------
    gamma : float
        Discount in ``(0, 1]``.
    discount_mode : {"edge", "time"}
        ``gamma`` per edge (Sec. 3.2.1) or ``gamma^t(e)``.
    goal_reward : float
        ``r^goal`` given on reaching the goal (Sec. 3.2.1).
    time_reward : float
        The prior reward model of the local controllers: ``-time_reward`` per second
        (Sec. 3.4.2: "estimated time-dependent costs").
    n_successors : int
        Successor candidates per visited node (Sec. 3.3.1).
    successor_steps : int
        Control steps of a candidate's control law.
    theta_min : float
        Rejection radius ``theta_min^exp`` in the graph metric.
    k_best : int
        Candidates inserted as terminal nodes before each planning.
    connect_radius : float
        New nodes get edges to and from all nodes within this distance.
    arrival_tolerance : float
        A traversal succeeds if it ends this close to the edge's target.
    resolution_levels : int
        Finer resolutions tried when the exploration fails (``theta_min`` and
        ``successor_steps`` halved each time); beyond them the goal counts as unreachable.
    resolution_time : float
        Training time [s] of one resolution before a finer one is used.
    epsilon : float
        Exploration rate of the epsilon-greedy online experience (Sec. 3.3.2).
    confidence_exploration : bool
        The random action of epsilon-greedy selection favors unvisited edges of low confidence
        weight, ``P(e) ~ 1 / w_e`` (Sec. 3.4; :func:`.reward_prediction.confidence_probabilities`)
        instead of a uniform out-edge.
    refine_every : int
        Episodes of online experience between node insertions.
    nodes_per_refinement : int
        New nodes per insertion.
    refine_theta : float
        Rejection radius of refinement successors.
    selection_temperature : float
        ``tau`` of the refinement node selection.
    control_variation, time_variation : float
        ``s_u`` and ``s_t`` of the control-law variation.
    max_episode_edges : int
        Bound on the edges of one episode.
    replan_tolerance : float
        An experienced reward farther than this from its prediction triggers re-planning.
    greedy_edges : {"all", "experienced"}
        Edges of the evaluated greedy policy (:meth:`GraphAgent.evaluate`,
        :meth:`GraphAgent.greedy_path`): all real edges, unvisited ones at their predicted
        reward, or only the experienced (visited) edges. Learning uses all edges either way.
    experience_update : {"last", "mean"}
        A visited edge's reward and time after a further traversal: the latest traversal's, or
        the mean over all its traversals (:meth:`.state_graph.StateGraph.set_experienced`).
    use_prediction : bool
        Reward prediction on (Sec. 3.4) or off (edges keep the local controller's estimate).
    prediction : PredictionConfig
        Reward-prediction parameters.
    """

    gamma: float = 1.0
    discount_mode: str = "edge"
    goal_reward: float = 10.0
    time_reward: float = 1.0
    n_successors: int = 8
    successor_steps: int = 4
    theta_min: float = 0.08
    k_best: int = 5
    connect_radius: float = 0.2
    arrival_tolerance: float = 0.02
    resolution_levels: int = 2
    resolution_time: float = 300.0
    epsilon: float = 0.1
    confidence_exploration: bool = False
    refine_every: int = 1
    nodes_per_refinement: int = 5
    refine_theta: float = 0.03
    selection_temperature: float = 1.0
    control_variation: float = 0.3
    time_variation: float = 0.3
    max_episode_edges: int = 300
    replan_tolerance: float = 1e-6
    greedy_edges: str = "all"
    experience_update: str = "last"
    use_prediction: bool = True
    prediction: PredictionConfig = field(default_factory=PredictionConfig)

    def __post_init__(self) -> None:
        if not 0 < self.gamma <= 1:
            raise ConfigError(f"gamma must lie in (0, 1], got {self.gamma}")
        if self.discount_mode not in DISCOUNT_MODES:
            raise ConfigError(f"discount_mode must be one of {DISCOUNT_MODES}, "
                              f"got {self.discount_mode!r}")
        if self.greedy_edges not in GREEDY_EDGES:
            raise ConfigError(f"greedy_edges must be one of {GREEDY_EDGES}, "
                              f"got {self.greedy_edges!r}")
        if self.experience_update not in EXPERIENCE_UPDATES:
            raise ConfigError(f"experience_update must be one of {EXPERIENCE_UPDATES}, "
                              f"got {self.experience_update!r}")
        for name in ("n_successors", "successor_steps", "k_best", "refine_every",
                     "max_episode_edges"):
            check_steps(name, getattr(self, name))
        check_positive(self, "theta_min", "connect_radius", "arrival_tolerance", "refine_theta",
                       "selection_temperature", "resolution_time")
        check_nonnegative(self, "resolution_levels", "nodes_per_refinement")
        if not 0 <= self.epsilon <= 1:
            raise ConfigError(f"epsilon must lie in [0, 1], got {self.epsilon}")
