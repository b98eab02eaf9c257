"""Progress bar over trials (tqdm, on stderr); silent when stderr is not a terminal."""

from __future__ import annotations

import sys

from tqdm import tqdm


def trial_progress(name: str, total: int, initial: int, enabled: bool | None = None) -> tqdm:
    """A tqdm bar counting finished trials.

    Parameters
    ----------
    name : str
        Shown as the bar's label.
    total, initial : int
        Number of trials, and how many were already finished (resumed) at the start.
    enabled : bool or None
        ``None`` shows the bar only when stderr is a terminal.
    """
    if enabled is None:
        isatty = getattr(sys.stderr, "isatty", None)
        enabled = bool(isatty and isatty())
    return tqdm(
        total=total,
        initial=initial,
        desc=name,
        unit="trial",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
    )
