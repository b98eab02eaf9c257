r"""CoP reference trajectories of the ch. 6 experiments [m, relative to the polygon's centre].

- :func:`rounded_rectangle` (Sec. 6.4.4): a point at ``phase`` (laps) along a rectangle with
  half sides ``a, b`` and corner radius ``r``, centred at the origin, run counter-clockwise at
  constant speed from ``(a, 0)``; the perimeter is ``4 (a - r) + 4 (b - r) + 2 pi r``;
- :func:`figure_eight` (Sec. 6.4.3): ``(A_x \sin 4 \pi \phi, A_y \sin 2 \pi \phi)`` at phase
  ``phi`` (laps), two lobes side by side.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import BoundsError
from ocskills.core.shapes import FloatArray, check_array


def rounded_rectangle(phase: ArrayLike, half: ArrayLike, radius: float) -> FloatArray:
    """Points (..., 2) [m] at ``phase`` (...) [laps] of the rounded rectangle (module docstring).

    Parameters
    ----------
    phase : array_like
        Position along the perimeter in laps (any real; taken modulo 1).
    half : array_like, shape (2,)
        Half sides ``a`` (x) and ``b`` (y) [m], >= 0.
    radius : float
        Corner radius [m], in ``[0, min(a, b)]``.

    Raises
    ------
    BoundsError
        If a half side is negative or the radius outside ``[0, min(a, b)]``.
    """
    a, b = check_array("half", half, (2,))
    if a < 0 or b < 0 or not 0 <= radius <= min(a, b):
        raise BoundsError(f"rounded rectangle: half sides must be >= 0 and the corner radius in "
                          f"[0, min(half)], got half {[float(a), float(b)]}, radius {radius}")
    p = np.asarray(phase, dtype=float)
    r = float(radius)
    sx, sy = a - r, b - r
    quarter = np.pi * r / 2
    # segments counter-clockwise from (a, 0): (length, start point, direction or arc centre)
    lengths = np.array([sy, quarter, 2 * sx, quarter, 2 * sy, quarter, 2 * sx, quarter, sy])
    total = float(np.sum(lengths))
    if total <= 0:
        return np.zeros((*p.shape, 2))
    arc = np.mod(p, 1.0) * total
    ends = np.cumsum(lengths)
    seg = np.minimum(np.searchsorted(ends, arc, side="right"), lengths.size - 1)
    u = arc - (ends[seg] - lengths[seg])  # arc length into the segment
    lines = {0: ((a, 0.0), (0.0, 1.0)), 2: ((sx, b), (-1.0, 0.0)), 4: ((-a, sy), (0.0, -1.0)),
             6: ((-sx, -b), (1.0, 0.0)), 8: ((a, -sy), (0.0, 1.0))}
    corners = {1: ((sx, sy), 0.0), 3: ((-sx, sy), np.pi / 2), 5: ((-sx, -sy), np.pi),
               7: ((sx, -sy), 3 * np.pi / 2)}
    out = np.zeros((*p.shape, 2))
    for k, (start, direction) in lines.items():
        mask = seg == k
        out[mask] = np.array(start) + u[mask, None] * np.array(direction)
    for k, (centre, angle0) in corners.items():
        mask = seg == k
        angle = angle0 + (u[mask] / r if r > 0 else 0.0)
        out[mask] = np.array(centre) + r * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    return out


def figure_eight(phase: ArrayLike, amplitude: ArrayLike) -> FloatArray:
    """Points (..., 2) [m] at ``phase`` (...) [laps]: ``(A_x sin 4 pi phi, A_y sin 2 pi phi)``.

    ``amplitude`` (2,) [m] holds ``A_x`` and ``A_y``.
    """
    amp = check_array("amplitude", amplitude, (2,))
    p = 2 * np.pi * np.asarray(phase, dtype=float)
    return np.stack([amp[0] * np.sin(2 * p), amp[1] * np.sin(p)], axis=-1)
