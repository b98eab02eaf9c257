"""What a planner reports besides its plan: per-phase timings, iteration records, ``Plan.info``.

Every planner splits an iteration into the same four phases: linearization of the dynamics,
expansion of the cost (iLQG's ``quadratize``; AICO's task messages and control priors), the
backward pass (AICO: the message sweep) and the forward pass (line-search rollouts; AICO: the
simulation of the new mode). :class:`PhaseTimer` accumulates wall time and calls per phase;
:class:`IterationRecord` is what a per-iteration callback receives; :class:`SolveInfo` is the
shared base of the solvers' ``Plan.info`` records.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

#: The phases of a planner iteration, in the order of the fields of :class:`PhaseTimings`.
PHASES = ("linearize", "cost_expansion", "backward", "forward")


class PhaseTimings(NamedTuple):
    """Wall time [s] spent in each phase of a planner."""

    linearize: float = 0.0
    cost_expansion: float = 0.0
    backward: float = 0.0
    forward: float = 0.0

    @property
    def total(self) -> float:
        """Sum over the phases [s]."""
        return float(sum(self))


class PhaseCalls(NamedTuple):
    """Number of calls of each phase of a planner."""

    linearize: int = 0
    cost_expansion: int = 0
    backward: int = 0
    forward: int = 0


class PhaseTimer:
    """Accumulates wall time and calls per phase (:data:`PHASES`)."""

    def __init__(self) -> None:
        self._seconds = dict.fromkeys(PHASES, 0.0)
        self._calls = dict.fromkeys(PHASES, 0)

    def add(self, phase: str, start: float) -> None:
        """Add the time since ``start`` (a ``time.perf_counter()`` reading) to ``phase``."""
        self._seconds[phase] += time.perf_counter() - start
        self._calls[phase] += 1

    def timings(self) -> PhaseTimings:
        """Seconds per phase so far."""
        return PhaseTimings(**self._seconds)

    def calls(self) -> PhaseCalls:
        """Calls per phase so far."""
        return PhaseCalls(**self._calls)


def timings_since(timer: PhaseTimer, before: PhaseTimings) -> PhaseTimings:
    """Seconds per phase spent since the snapshot ``before`` of ``timer``."""
    now = timer.timings()
    return PhaseTimings(*(a - b for a, b in zip(now, before, strict=True)))


@dataclass(frozen=True)
class IterationRecord:
    """One planner iteration, as passed to a callback.

    Attributes
    ----------
    iteration : int
        Index of the iteration, from 1.
    cost : float
        Cost after the iteration (iLQG: the nominal trajectory's cost; AICO: the intrinsic cost
        ``L`` of the accepted mode, NaN for a rejected guarded sweep).
    regularization : float
        iLQG: ``mu`` of the iteration's backward pass; AICO: the proximal weight ``lambda`` of
        the sweep (0 without the guard); Riccati: 0.
    step : float
        iLQG: the accepted line-search step ``alpha`` (NaN: rejected); AICO: the learning rate
        ``eta``; Riccati: 1.
    accepted : bool
        Whether the iteration changed the trajectory.
    timings : PhaseTimings
        Wall time [s] per phase spent in this iteration.
    """

    iteration: int
    cost: float
    regularization: float
    step: float
    accepted: bool
    timings: PhaseTimings


#: ``callback(record)`` after every iteration; returning ``True`` stops the planner.
IterationCallback = Callable[[IterationRecord], "bool | None"]


def stop_requested(callback: IterationCallback | None, record: IterationRecord) -> bool:
    """Call ``callback`` with ``record``; whether it asked to stop (returned ``True``)."""
    return callback is not None and callback(record) is True


@dataclass(frozen=True, kw_only=True, eq=False)
class SolveInfo:
    """Shared part of every planner's ``Plan.info`` record.

    Attributes
    ----------
    stop_reason : str
        Why the planner stopped (each solver documents its reasons; ``"callback"``: the
        callback asked to stop).
    timings : PhaseTimings
        Wall time [s] per phase over the whole solve.
    calls : PhaseCalls
        Calls of each phase over the whole solve.
    expected_cost : float or None
        Expected cost under the solver's noise model, where it has one.
    """

    stop_reason: str = "not_reported"
    timings: PhaseTimings = field(default_factory=PhaseTimings)
    calls: PhaseCalls = field(default_factory=PhaseCalls)
    expected_cost: float | None = None

