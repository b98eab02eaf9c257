"""The budget of a search loop and the driver that runs its iterations.

Both loops (:func:`~ocskills.learn.policy_search.loop.optimize` and
:func:`~ocskills.learn.policy_search.contextual.loop.optimize_contextual`) stop when the
:class:`Budget` is spent, the search reports a stop reason (a converged distribution) or the
callback returns ``False``; :func:`run_iterations` owns that logic and the progress bar.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ocskills.core.exceptions import ConfigError
from ocskills.learn.policy_search.base import SearchBase

__all__ = ["Budget", "Iteration", "run_iterations"]


@dataclass(frozen=True)
class Budget:
    """When a search loop stops: after ``n_iterations`` updates and/or ``n_episodes`` episodes.

    Attributes
    ----------
    n_iterations : int, optional
        Maximum number of iterations (positive).
    n_episodes : int, optional
        Episode budget (positive); no iteration starts once it is reached (the last may
        overshoot by less than one iteration). At least one of the two is required.

    Raises
    ------
    ConfigError
        Neither budget given, or one that is not a positive integer (a zero budget would return
        a result without any candidate, ``best_cost = inf``).
    """

    n_iterations: int | None = None
    n_episodes: int | None = None

    def __post_init__(self) -> None:
        if self.n_iterations is None and self.n_episodes is None:
            raise ConfigError("give n_iterations and/or n_episodes as the search budget")
        for name in ("n_iterations", "n_episodes"):
            v = getattr(self, name)
            if v is None:
                continue
            try:
                whole = not isinstance(v, bool) and int(v) == v and v >= 1
            except (TypeError, ValueError, OverflowError):
                whole = False
            if not whole:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))

    def stop(self, iterations: int, episodes: int, search: SearchBase) -> str | None:
        """Why no further iteration starts, or ``None``.

        ``"n_iterations"``, ``"n_episodes"`` or the search's own criterion.
        """
        if self.n_iterations is not None and iterations >= self.n_iterations:
            return "n_iterations"
        if self.n_episodes is not None and episodes >= self.n_episodes:
            return "n_episodes"
        return search.stop_reason


@contextmanager
def _progress_bar(enabled: bool, total: int | None, name: str) -> Iterator[Any]:
    """A tqdm bar on stderr while the loop runs (``None`` when disabled)."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=name, unit="it", leave=False)
    try:
        yield bar
    finally:
        bar.close()


#: One iteration of a loop: runs it and returns ``(episodes used so far, go on?, progress
#: note)``; ``go on = False`` when the callback asked to stop.
Iteration = Callable[[], tuple[int, bool, str]]


def run_iterations(
    budget: Budget, search: SearchBase, iteration: Iteration, *, progress: bool = False
) -> tuple[int, str]:
    """Run ``iteration`` until the budget, the search or the callback stops it.

    Returns
    -------
    iterations : int
        Iterations run.
    stop_reason : str
        ``"n_iterations"``, ``"n_episodes"``, ``"callback"`` or the search's own criterion.
    """
    n, used = 0, 0
    with _progress_bar(progress, budget.n_iterations, type(search).__name__) as bar:
        while (stop := budget.stop(n, used, search)) is None:
            used, go_on, note = iteration()
            n += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"{note}, episodes={used}")
            if not go_on:
                return n, "callback"
    return n, stop
