"""Contextual policy search: a conditional policy ``pi(w | s)`` for changing situations.

Thesis ch. 9.4 and ch. 10: the episode's situation ``s`` (target, wind, push force) is drawn
from the task's context distribution, the search proposes parameters ``w`` for it
(:meth:`ContextualPolicySearch.ask`) and learns from the triples ``<s_i, w_i, C_i>``
(:meth:`ContextualPolicySearch.tell`); :func:`optimize_contextual` is the loop and
:class:`RWR` (reward-weighted regression, a linear-Gaussian ``pi(w | s)``) the first learner.
"""

from ocskills.learn.policy_search.contextual.interface import (
    CallableContextualEvaluator,
    ContextualEvaluator,
    ContextualPolicySearch,
    ContextualSamples,
)
from ocskills.learn.policy_search.contextual.loop import (
    ContextualCurve,
    ContextualIterationInfo,
    ContextualResult,
    optimize_contextual,
)
from ocskills.learn.policy_search.contextual.policy import (
    ConditionalPolicy,
    LinearGaussianPolicy,
    context_features,
)
from ocskills.learn.policy_search.contextual.rwr import (
    RWR,
    rwr_weights,
    weighted_linear_regression,
)

__all__ = [
    "RWR",
    "CallableContextualEvaluator",
    "ConditionalPolicy",
    "ContextualCurve",
    "ContextualEvaluator",
    "ContextualIterationInfo",
    "ContextualPolicySearch",
    "ContextualResult",
    "ContextualSamples",
    "LinearGaussianPolicy",
    "context_features",
    "optimize_contextual",
    "rwr_weights",
    "weighted_linear_regression",
]
