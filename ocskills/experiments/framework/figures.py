"""Figure helpers for experiments: headless matplotlib figures saved atomically as PNG.

Use :func:`new_figure` (a ``matplotlib.figure.Figure`` on the Agg canvas, no pyplot, so it works
in worker processes and without a display) and :func:`save_figure` inside ``make_figures``.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ocskills.core.io import atomic_write_bytes


def new_figure(**kwargs: Any) -> Figure:
    """A matplotlib figure drawn by the Agg backend (keyword arguments go to ``Figure``)."""
    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Save ``fig`` as a PNG at ``path`` atomically and return the path."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return atomic_write_bytes(path, buf.getvalue())
