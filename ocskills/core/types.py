"""Array type aliases used in the signatures of the whole package."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
"""A float64 array (states, controls, gains, costs)."""

IntArray = NDArray[np.int64]
"""An int64 array (indices, counts)."""

BoolArray = NDArray[np.bool_]
"""A boolean array (masks, active sets)."""

__all__ = ["BoolArray", "FloatArray", "IntArray"]
