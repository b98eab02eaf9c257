r"""Executing motion templates on a task: one template, or an episode of decisions.

A template ``m_p`` with parameters ``w`` runs from state ``x`` for ``n = max(1, round(d / dt))``
control steps, ``u_j = clip(u_p(x_j, j dt; w))``, ``x_{j+1}`` the task's step (symbolic or
MuJoCo), until ``c_p`` holds or the task's state is terminal (:func:`run_template`). An episode
(:func:`run_episode`) starts with the set's start template at ``task.initial_state`` and asks a
:class:`Decider` at each decision point ``sigma_k`` for a template allowed after the previous
one and its parameters, until a template that ends the episode, a terminal state, or
``max_steps`` steps. With ``finish_final`` the cap bounds only the templates before the one that
ends the episode, which runs its whole duration (Sec. 7.5.1.1: "m5 is always the final template
and runs for 20 s. Subsequently the episode is ended").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.rollout import StepFunction, simulate, simulator_step
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.types import FloatArray
from ocskills.movement.templates.template import MotionTemplate
from ocskills.movement.templates.template_set import TemplateSet
from ocskills.tasks.base import BACKENDS, EpisodicTask


@dataclass(frozen=True)
class Segment:
    """One executed template.

    Attributes
    ----------
    template : int
        Template index ``p``.
    parameters : ndarray, shape (k_p,)
        ``w_p``.
    states : ndarray, shape (n + 1, n_x)
        ``x_0 .. x_n`` (``x_0`` the decision state).
    controls : ndarray, shape (n, n_u)
        Applied torques (clipped to the task's bounds).
    step_costs : ndarray, shape (n,)
        The task's step costs (event costs included).
    last_torque : ndarray, shape (n_u,)
        ``u_t`` before the template (the previous template's last applied torque).
    terminated : bool
        The task's state became terminal.
    """

    template: int
    parameters: FloatArray
    states: FloatArray
    controls: FloatArray
    step_costs: FloatArray
    last_torque: FloatArray
    terminated: bool

    @property
    def n_steps(self) -> int:
        """Executed control steps ``n`` (the SMDP duration ``d``)."""
        return int(self.step_costs.shape[0])


@dataclass(frozen=True)
class TemplatePolicy:
    """``u_p(x, j dt; w)`` of one template as a :class:`~ocskills.core.protocols.Policy`."""

    template: MotionTemplate
    parameters: FloatArray
    last_torque: FloatArray
    dt: float

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Torque at step ``t`` of the template (time ``t dt`` [s] since its start)."""
        return self.template.torque(x, t * self.dt, self.parameters, self.last_torque)


def run_template(
    task: EpisodicTask,
    template: MotionTemplate,
    parameters: FloatArray,
    x0: FloatArray,
    last_torque: FloatArray,
    step: StepFunction | None = None,
    index: int = 0,
    max_steps: int | None = None,
) -> Segment:
    """Execute one template from ``x0`` (module docstring).

    Parameters
    ----------
    task : EpisodicTask
        The task (bounds, costs, termination, and its step unless ``step`` is given).
    template : MotionTemplate
        The template ``m_p``.
    parameters : array_like, shape (k_p,)
        ``w_p`` (checked against ``W_p``).
    x0 : ndarray, shape (n_x,)
        Start state.
    last_torque : ndarray, shape (n_u,)
        ``u_t`` of the previous template (zeros at the start).
    step : callable, optional
        ``f(x, u, t)`` (default ``task.transition``).
    index : int
        Template index stored in the segment.
    max_steps : int, optional
        Cut the template after this many steps.

    Raises
    ------
    BoundsError, ShapeError, NonFiniteError
        Parameters outside ``W_p`` or malformed.
    """
    w = template.check_parameters(parameters)
    n = template.n_steps(w, task.dt)
    if max_steps is not None:
        n = min(n, max_steps)
    policy = TemplatePolicy(template, w, np.asarray(last_torque, dtype=np.float64), task.dt)

    def stop(x: FloatArray) -> bool:
        return bool(task.terminated(x)) or template.condition(x)

    def cost(x_t: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        return task.step_cost(x_t, u, t) + float(task.event_cost(x_t, u, x_next, t))

    run = simulate(step or task.transition, policy, np.asarray(x0, dtype=np.float64),
                   np.zeros((n, task.n_u)), task.control_bounds, n_steps=n, n_u=task.n_u,
                   terminated=stop, stage_cost=cost, label=f"template {template.name!r}")
    return Segment(index, w, run.states, run.controls, run.step_costs,
                   policy.last_torque.copy(), bool(task.terminated(run.states[-1])))


class Decider(Protocol):
    """Chooses ``(p, w_p)`` at decision point ``k`` from the state and the allowed templates."""

    def decide(
        self, x: FloatArray, last_torque: FloatArray, allowed: tuple[int, ...], k: int,
        rng: np.random.Generator,
    ) -> tuple[int, FloatArray] | None:
        """Template index (one of ``allowed``) and its parameters (k_p,); ``None`` stops."""
        ...


@dataclass(frozen=True)
class FixedSequence:
    """A :class:`Decider` that plays a given list of ``(template, parameters)`` decisions."""

    decisions: Sequence[tuple[int, Sequence[float]]]

    def decide(
        self, x: FloatArray, last_torque: FloatArray, allowed: tuple[int, ...], k: int,
        rng: np.random.Generator,
    ) -> tuple[int, FloatArray] | None:
        """The ``k``-th decision of the list, ``None`` past its end."""
        if k >= len(self.decisions):
            return None
        p, w = self.decisions[k]
        return int(p), np.asarray(w, dtype=np.float64)


@dataclass(frozen=True)
class UniformDecider:
    """A :class:`Decider` choosing uniformly among the allowed templates and inside ``W_p``."""

    templates: TemplateSet

    def decide(
        self, x: FloatArray, last_torque: FloatArray, allowed: tuple[int, ...], k: int,
        rng: np.random.Generator,
    ) -> tuple[int, FloatArray] | None:
        """A uniform template of ``allowed`` and uniform parameters in its box."""
        p = int(allowed[int(rng.integers(len(allowed)))])
        m = self.templates.templates[p]
        return p, rng.uniform(m.lower, m.upper)


@dataclass(frozen=True)
class TemplateEpisode:
    """An episode as the sequence of executed templates.

    Attributes
    ----------
    segments : tuple of Segment
        The decisions in order.
    terminated : bool
        Ended by a template that ends the episode or a terminal task state (not by
        ``max_steps``).
    """

    segments: tuple[Segment, ...]
    terminated: bool

    @property
    def controls(self) -> FloatArray:
        """All applied torques, shape (T, n_u)."""
        return np.vstack([s.controls for s in self.segments])

    @property
    def states(self) -> FloatArray:
        """All states ``x_0 .. x_T``, shape (T + 1, n_x)."""
        return np.vstack([self.segments[0].states[:1]] + [s.states[1:] for s in self.segments])

    @property
    def step_costs(self) -> FloatArray:
        """All step costs, shape (T,)."""
        return np.concatenate([s.step_costs for s in self.segments])

    @property
    def decisions(self) -> tuple[tuple[int, FloatArray], ...]:
        """``(p, w_p)`` of every decision."""
        return tuple((s.template, s.parameters) for s in self.segments)


def run_episode(
    task: EpisodicTask,
    templates: TemplateSet,
    decider: Decider,
    rng: SeedLike = None,
    max_steps: int | None = None,
    max_decisions: int = 1000,
    backend: str = "symbolic",
    finish_final: bool = False,
) -> TemplateEpisode:
    """Run an episode of template decisions (module docstring).

    Parameters
    ----------
    task : EpisodicTask
        The task (its ``initial_state`` gives ``x_0``).
    templates : TemplateSet
        Templates and successor relation.
    decider : Decider
        The decisions (the episode also ends when it returns ``None``).
    rng : seed or Generator
        Randomness of the start state and of the decider.
    max_steps : int, optional
        Cap on the episode's control steps (default: none).
    max_decisions : int
        Cap on the number of decisions.
    backend : {"symbolic", "mujoco"}
        Where the templates run.
    finish_final : bool
        A template that ends the episode, once chosen before the cap, runs its whole duration
        (the episode may then last longer than ``max_steps``); otherwise it is cut at the cap
        like any other template.

    Raises
    ------
    ConfigError
        A decision not allowed after the previous template, a bad backend or cap.
    BoundsError
        Parameters outside their template's box.
    """
    if backend not in BACKENDS or backend not in task.backends:
        raise ConfigError(f"backend {backend!r} not available; valid: {', '.join(task.backends)}")
    if max_decisions < 1 or (max_steps is not None and max_steps < 1):
        raise ConfigError(f"caps must be >= 1, got {max_decisions=}, {max_steps=}")
    gen = make_rng(rng)
    x = np.asarray(task.initial_state(gen, None), dtype=np.float64)
    u_last = np.zeros(templates.n_u)
    simulator = task.simulator() if backend == "mujoco" else None
    segments: list[Segment] = []
    previous: int | None = None
    steps = 0
    done = False
    while len(segments) < max_decisions and not done:
        choice = decider.decide(x, u_last, templates.allowed(previous), len(segments), gen)
        if choice is None:
            break
        p, w = choice
        template = templates.templates[templates.check_next(previous, p)]
        step = None if simulator is None else simulator_step(simulator, x)
        final = finish_final and template.ends_episode
        left = None if max_steps is None or final else max_steps - steps
        seg = run_template(task, template, w, x, u_last, step, p, left)
        segments.append(seg)
        steps += seg.n_steps
        x, u_last, previous = seg.states[-1], seg.controls[-1].copy(), p
        cut = seg.n_steps < template.n_steps(seg.parameters, task.dt) and seg.n_steps == left
        done = seg.terminated or (template.ends_episode and not cut)
        if left is not None and seg.n_steps >= left:
            break
    if not segments:
        raise ConfigError("the episode has no decision (the decider stopped at once)")
    return TemplateEpisode(tuple(segments), done)
