r"""SMDP transitions of motion-template episodes (ch. 7.3.1), stored in the FQI :class:`History`.

Each executed template ``m_p`` with parameters ``w_p`` gives one transition
``(z_k, w_p, r_k, z_{k+1}, d_k)`` with option index ``p``: ``z = [obs(x), u_t]`` the decision
state extended by the last torque (a template's Q^p uses ``z`` whole or only ``obs(x)``,
:meth:`~ocskills.movement.templates.TemplateSet.template_state`), ``w_p`` zero-padded to
``k_max``, ``d_k`` the template's control steps and the reward discounted inside the template,

.. math:: r_k = \sum_{j=0}^{d_k - 1} e^{-\beta j\,dt}\, r_{k,j}, \qquad r_{k,j} = -c(x_j, u_j),

so that the targets ``r_k + e^{-\beta d_k dt} V(z_{k+1})`` of eq. (7.4) are the base's
:func:`~ocskills.learn.value.fqi.bellman_targets` with ``gamma = exp(-beta dt)``
(:func:`smdp_gamma`). The transition of a template that ends the episode (or reaches a terminal
state) is terminal.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.types import FloatArray
from ocskills.learn.value.collect import Observation, identity
from ocskills.learn.value.history import Transitions, concatenate
from ocskills.movement.templates.execute import Decider, TemplateEpisode, run_episode
from ocskills.movement.templates.template_set import TemplateSet
from ocskills.tasks.base import EpisodicTask


def smdp_gamma(beta: float, dt: float) -> float:
    """Per-step discount ``exp(-beta dt)`` of the continuous-time SMDP (``beta`` [1/s]).

    Raises
    ------
    ConfigError
        For ``beta < 0`` or ``dt <= 0`` (or non-finite values).
    """
    if not (np.isfinite(beta) and beta >= 0.0 and np.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"need beta >= 0 [1/s] and dt > 0 [s], got beta={beta}, dt={dt}")
    return float(np.exp(-beta * dt))


def discounted_reward(step_costs: FloatArray, gamma: float) -> float:
    """``sum_j gamma^j (-c_j)`` over a template's step costs (n,)."""
    c = np.asarray(step_costs, dtype=np.float64)
    return float(-np.sum(np.power(gamma, np.arange(c.shape[0])) * c))


def episode_smdp_transitions(
    episode: TemplateEpisode,
    templates: TemplateSet,
    beta: float,
    dt: float,
    observe: Observation = identity,
) -> Transitions:
    """The SMDP transitions of one template episode (module docstring).

    Parameters
    ----------
    episode : TemplateEpisode
        Executed templates.
    templates : TemplateSet
        Their set (padding, which templates end the episode).
    beta : float
        Discount rate [1/s] (0.2 in Sec. 7.5.1.1).
    dt : float
        Control step [s].
    observe : callable
        State -> observation map (e.g. wrapped angles).
    """
    gamma = smdp_gamma(beta, dt)
    segs = episode.segments
    starts = observe(np.vstack([s.states[0] for s in segs]))
    ends = observe(np.vstack([s.states[-1] for s in segs]))
    u_before = np.vstack([s.last_torque for s in segs])
    u_after = np.vstack([s.controls[-1] for s in segs])
    last = len(segs) - 1
    return Transitions(
        np.hstack([starts, u_before]),
        np.vstack([templates.pad(s.template, s.parameters) for s in segs]),
        np.array([discounted_reward(s.step_costs, gamma) for s in segs]),
        np.hstack([ends, u_after]),
        np.array([s.n_steps for s in segs], dtype=np.int64),
        np.array([s.terminated or (k == last and episode.terminated) for k, s in enumerate(segs)]),
        np.array([s.template for s in segs], dtype=np.int64),
    )


def collect_template_transitions(
    task: EpisodicTask,
    templates: TemplateSet,
    decider: Decider,
    n_episodes: int,
    beta: float = 0.2,
    rng: SeedLike = None,
    observe: Observation = identity,
    max_steps: int | None = None,
    finish_final: bool = False,
) -> tuple[Transitions, tuple[float, ...]]:
    """``n_episodes`` template episodes as one block of SMDP transitions, and their returns.

    The return of an episode is ``sum_t r_t`` over all its steps (undiscounted); ``max_steps``
    and ``finish_final`` as in :func:`~ocskills.movement.templates.run_episode`.

    Raises
    ------
    ConfigError
        For ``n_episodes < 1`` and the errors of
        :func:`~ocskills.movement.templates.run_episode`.
    """
    if n_episodes < 1:
        raise ConfigError(f"n_episodes must be >= 1, got {n_episodes}")
    gen = make_rng(rng)
    blocks, returns = [], []
    for _ in range(n_episodes):
        ep = run_episode(task, templates, decider, gen, max_steps=max_steps,
                         finish_final=finish_final)
        blocks.append(episode_smdp_transitions(ep, templates, beta, task.dt, observe))
        returns.append(-float(np.sum(ep.step_costs)))
    return concatenate(*blocks), tuple(returns)
