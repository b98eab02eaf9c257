"""Learning curves of the chapter 3 learners: greedy returns at checkpoints of training time."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

from ocskills.core.exceptions import ConfigError


class Learner(Protocol):
    """A learner trained by interaction time and evaluated by its greedy policy."""

    training_time: float

    def train(self, until_time: float, max_episodes: int = ...) -> object:
        """Train until ``until_time`` seconds of interaction."""
        ...

    def evaluate(self) -> tuple[float, bool]:
        """Return of the greedy policy and whether it reaches the goal."""
        ...


def learning_curve(
    learner: Learner,
    checkpoints: Sequence[float],
    after: Callable[[], None] | None = None,
) -> list[float]:
    """Train to each checkpoint [s] in turn and record the greedy return there.

    ``after()`` (if given) runs after each evaluation, e.g. to take snapshots.
    """
    out = []
    for t in checkpoints:
        learner.train(float(t))
        out.append(float(learner.evaluate()[0]))
        if after is not None:
            after()
    return out


def first_reaching(
    checkpoints: Sequence[float], returns: Sequence[float], threshold: float
) -> float | None:
    """The first checkpoint whose return is at least ``threshold`` (``None`` if none is)."""
    hit = [float(t) for t, r in zip(checkpoints, returns, strict=True) if r >= threshold]
    return hit[0] if hit else None


def check_checkpoints(config: Mapping[str, Any]) -> None:
    """Refuse the budget's ``checkpoints`` [s] unless they increase strictly.

    Raises
    ------
    ConfigError
        Naming the checkpoints.
    """
    times = [float(t) for t in config["checkpoints"]]
    if any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise ConfigError(f"checkpoints must increase strictly, got {config['checkpoints']}")
