r"""LAWER for motion templates (Sec. 7.4): SMDP FQI with one optimized-LAWER model per template.

:class:`SmdpLawer` is :class:`~ocskills.learn.value.smdp_fqi.SmdpFqi` with a
:class:`~ocskills.learn.value.template_lawer.TemplateLawer` per template: each FQI iteration
fits ``Q^p`` / ``V^p`` on ``H^p`` with the targets ``r_i + exp(-beta d_i dt) V(z'_i)``,
``V = max_p V^p`` over the allowed successors (eq. (7.4)); after the iterations each model fits
its parameter policy ``pi_p(w | s)`` (eq. (4.17) over ``W_p``). Its :meth:`SmdpLawer.decider`
selects the template by the soft-max over the ``V^p`` and samples ``w ~ pi_p`` (exploring), or
takes the best template and ``mu_p(s)`` (greedy). :func:`learn_templates` runs the cycles of
Sec. 7.5: ``L`` exploring episodes and one greedy episode per data collection, FQI, and the
greedy evaluation.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.types import FloatArray
from ocskills.learn.value.collect import Observation, identity
from ocskills.learn.value.history import Transitions
from ocskills.learn.value.smdp_collect import collect_template_transitions
from ocskills.learn.value.smdp_fqi import SmdpFqi, TemplateDecider
from ocskills.learn.value.template_lawer import TemplateLawer
from ocskills.movement.templates.execute import TemplateEpisode, run_episode
from ocskills.movement.templates.template_set import TemplateSet
from ocskills.tasks.base import EpisodicTask


class SmdpLawer(SmdpFqi):
    """SMDP FQI with optimized LAWER per template (module docstring).

    Parameters
    ----------
    templates : TemplateSet
        Templates, successors and state extension.
    models : sequence of TemplateLawer
        One model per template, each on its template's parameter box.
    n_s, beta, dt, iterations, temperature, seed
        As in :class:`~ocskills.learn.value.smdp_fqi.SmdpFqi`.

    Raises
    ------
    ConfigError
        A model whose box differs from its template's.
    """

    def __init__(
        self,
        templates: TemplateSet,
        models: Sequence[TemplateLawer],
        n_s: int,
        beta: float = 0.2,
        dt: float = 0.05,
        iterations: int = 50,
        temperature: float = 1.0,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(templates, models, n_s, beta, dt, iterations, temperature, seed)
        for m, model in zip(templates.templates, models, strict=True):
            if model.lower.shape != m.lower.shape or not (
                np.array_equal(model.lower, m.lower) and np.array_equal(model.upper, m.upper)
            ):
                raise ConfigError(f"the model of template {m.name!r} needs its box W_p")
        self.lawer_models = tuple(models)

    def improve(self, data: Transitions) -> None:
        """Fit every fitted template's parameter policy (``u_exp`` and eq. (4.17))."""
        for p, model in enumerate(self.lawer_models):
            if self._fitted[p]:
                model.fit_policy()

    def decider(self, observe: Observation = identity, explore: bool = True) -> LawerDecider:
        """Soft-max template and sampled ``w`` (``explore``), or best template and ``mu(s)``."""
        return LawerDecider(self, observe, explore, self.lawer_models)


@dataclass(frozen=True)
class LawerDecider(TemplateDecider):
    """Decisions of a :class:`SmdpLawer` (a :class:`~ocskills.movement.templates.Decider`).

    Templates without data have probability 0 unless no allowed template has data (then they
    are uniform); a template without data draws ``w`` from its initial distribution.
    ``models`` are the learner's template models.
    """

    models: tuple[TemplateLawer, ...]

    def decide(
        self, x: FloatArray, last_torque: FloatArray, allowed: tuple[int, ...], k: int,
        rng: np.random.Generator,
    ) -> tuple[int, FloatArray] | None:
        """Template of ``allowed`` and its parameters at ``z = [obs(x), u_t]``."""
        p, z, _ = self.choose(x, last_torque, allowed, rng)
        model = self.models[p]
        zp = self.learner.templates.template_state(p, z[None, :])
        if self.explore or model.fitted is None:
            return p, model.sample(zp, rng)[0]
        return p, model.greedy(zp)[1][0]


@dataclass(frozen=True)
class TemplateCycleRecord:
    """One data collection / FQI cycle of :func:`learn_templates`.

    Attributes
    ----------
    cycle : int
        Cycle index (0-based).
    n_samples : int
        SMDP transitions in the history.
    n_episodes : int
        Episodes collected so far (over all tasks).
    greedy_return : float
        Return of the greedy template policy (evaluation after the fit; the mean over the
        tasks), over the episode's first ``return_steps`` steps if given.
    greedy_episode : TemplateEpisode
        Its episode (on the first task).
    wall_time_s : float
        Wall time of the cycle [s].
    task_returns : tuple of float
        The greedy return on every task.
    task_episodes : tuple of TemplateEpisode
        The greedy episode on every task.
    """

    cycle: int
    n_samples: int
    n_episodes: int
    greedy_return: float
    greedy_episode: TemplateEpisode
    wall_time_s: float
    task_returns: tuple[float, ...] = ()
    task_episodes: tuple[TemplateEpisode, ...] = ()


def learn_templates(
    learner: SmdpLawer,
    task: EpisodicTask | Sequence[EpisodicTask],
    cycles: int,
    n_explore: int,
    observe: Observation = identity,
    max_steps: int | None = None,
    beta: float = 0.2,
    rng: SeedLike = None,
    finish_final: bool = False,
    return_steps: int | None = None,
) -> list[TemplateCycleRecord]:
    """Cycles of Sec. 7.5: ``n_explore`` exploring + 1 greedy episode, FQI, greedy evaluation.

    With several tasks (e.g. one per push force, Sec. 7.5.2) every cycle collects the episodes
    on each task in turn, then fits once and evaluates the greedy policy on each. ``max_steps``
    and ``finish_final`` bound the episodes as in
    :func:`~ocskills.movement.templates.run_episode`; the greedy returns sum the first
    ``return_steps`` step costs (all of them by default), so that methods whose episodes differ
    in length can be compared on one window.

    Raises
    ------
    ConfigError
        For ``cycles < 1``, ``n_explore < 1`` or no task.
    """
    tasks = [task] if isinstance(task, EpisodicTask) else list(task)
    if cycles < 1 or n_explore < 1 or not tasks:
        raise ConfigError(f"need cycles >= 1, n_explore >= 1 and a task, got {cycles}, "
                          f"{n_explore}, {len(tasks)} tasks")
    gen = make_rng(rng)
    templates = learner.templates
    records = []
    for c in range(cycles):
        t0 = time.perf_counter()
        for t in tasks:
            for n, explore in ((n_explore, True), (1, False)):
                data, _ = collect_template_transitions(
                    t, templates, learner.decider(observe, explore), n, beta, gen, observe,
                    max_steps, finish_final,
                )
                learner.add(data)
        learner.fit()
        episodes = tuple(run_episode(t, templates, learner.decider(observe, False), gen,
                                     max_steps=max_steps, finish_final=finish_final)
                         for t in tasks)
        returns = tuple(-float(np.sum(e.step_costs[:return_steps])) for e in episodes)
        records.append(TemplateCycleRecord(
            c, len(learner.history), (c + 1) * (n_explore + 1) * len(tasks),
            float(np.mean(returns)), episodes[0], time.perf_counter() - t0, returns, episodes,
        ))
    return records
