"""No controller: zero commands."""

from __future__ import annotations

import numpy as np

from ocskills.core.types import FloatArray


class ZeroPolicy:
    """No controller: ``u_t = 0`` (under control noise the executed controls are the noise only).

    Parameters
    ----------
    n_u : int
        Control dimension.
    """

    def __init__(self, n_u: int) -> None:
        self.n_u = int(n_u)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Zeros (n_u,)."""
        return np.zeros(self.n_u)
