"""Model learning (ch. 8.2.3): a FIFO sample buffer and an LWR dynamics model for planning."""

from ocskills.learn.model_learning.buffer import (
    DEFAULT_CAPACITY,
    SampleBuffer,
    finite_difference_velocities,
)
from ocskills.learn.model_learning.learned_dynamics import LwrDynamics
from ocskills.learn.regression.lwr import (
    LinearModel,
    LwrIndex,
    LwrPrediction,
    build_index,
    global_linear_fit,
    local_linear_fit,
    lwr_predict,
    suggest_bandwidth,
)

__all__ = [
    "DEFAULT_CAPACITY",
    "LinearModel",
    "LwrDynamics",
    "LwrIndex",
    "LwrPrediction",
    "SampleBuffer",
    "build_index",
    "finite_difference_velocities",
    "global_linear_fit",
    "local_linear_fit",
    "lwr_predict",
    "suggest_bandwidth",
]
