r"""Graph refinement (thesis Sec. 3.3.2): which node to refine and its new successor.

The optimization score of node ``x_i`` is the reward of the best path from the start to the
goal via ``x_i``, ``sigma_opt(x_i) = R^S(x_i) + V(x_i)``. The selection probability grows with
``sigma_opt`` and falls with the out-degree ``d_i``; since the scores are sums of (mostly
negative) rewards, "proportional to ``sigma_opt``" is read as

.. math:: P(x_i) \propto \frac{\exp((\sigma_{opt}(x_i) - \max_k \sigma_{opt}(x_k)) / \tau)}
          {\max(d_i, 1)}

(``tau`` the temperature; nodes without a path from the start to the goal are never selected).
The new successor comes from a random variation of the control law of the best outgoing edge:
controls ``u + s_u h eps`` (``h`` the half widths of the control box, ``eps ~ N(0, I)``, one draw
for the whole law) over ``round(n exp(s_t eta))`` steps, ``eta ~ N(0, 1)``.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.types import FloatArray, IntArray


def selection_probabilities(
    opt_score: FloatArray, out_degree: IntArray, temperature: float
) -> FloatArray:
    """``P(x_i)`` of the module docstring (n,); all zeros if no score is finite."""
    finite = np.isfinite(opt_score)
    p = np.zeros(opt_score.size)
    if not np.any(finite):
        return p
    s = opt_score[finite]
    p[finite] = np.exp((s - s.max()) / temperature) / np.maximum(out_degree[finite], 1)
    return np.asarray(p / p.sum())


def vary_control_law(
    rng: np.random.Generator,
    controls: FloatArray,
    control_std: float,
    time_std: float,
    lower: FloatArray,
    upper: FloatArray,
    max_steps: int,
) -> FloatArray:
    """A random variation of an open-loop control law (module docstring), clipped to the box."""
    n = controls.shape[0]
    n_new = int(np.clip(round(n * np.exp(time_std * rng.standard_normal())), 1, max_steps))
    base = controls[np.minimum(np.arange(n_new), n - 1)]
    half = 0.5 * (upper - lower)
    varied = base + control_std * half * rng.standard_normal(controls.shape[1])
    return np.asarray(np.clip(varied, lower, upper))
