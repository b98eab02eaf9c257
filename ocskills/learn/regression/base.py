"""The regressor interface shared by value functions and model learning.

A :class:`Regressor` is a configuration; ``fit`` returns a new :class:`Predictor` (the fitted
function) and leaves the regressor unchanged, so one regressor serves every FQI iteration.
Inputs ``z`` have shape (N, d), scalar targets ``y`` shape (N,), optional sample weights
``u >= 0`` shape (N,) (weighted least squares ``min sum_i u_i (y_i - f(z_i))^2``).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from ocskills.core.types import FloatArray


@runtime_checkable
class Predictor(Protocol):
    """A fitted scalar function ``f(z)``."""

    def predict(self, inputs: FloatArray) -> FloatArray:
        """``f(z)`` at inputs (Q, d); returns (Q,)."""
        ...


@runtime_checkable
class Regressor(Protocol):
    """A regression procedure: ``Regress(D)`` (4.2) or ``WeightedRegress(D, U)`` (4.12)."""

    def fit(
        self, inputs: FloatArray, targets: FloatArray, sample_weight: FloatArray | None = None
    ) -> Predictor:
        """Fit to inputs (N, d) and targets (N,), optionally weighted (N,)."""
        ...
