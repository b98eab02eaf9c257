r"""Cannon toy task of ch. 10.5: an episodic contextual task (one action = one parameter vector).

Context ``s^0 = [d, f]``: target distance ``d`` in [0, 10] m and wind force ``f`` in [0, 1] N.
Parameters ``w = [alpha, v]``: launch angle in [0, pi/2] rad and speed in [0, 10] m/s. A 1 kg
ball is launched from the origin at ground level; gravity ``g`` and a constant horizontal wind
force ``f`` **along the shot** (+x, a tail wind: our choice, so that every target in [0, 10] m is
reachable for every wind) act on it. Closed-form ballistics:

.. math:: x(t) = v\cos\alpha\,t + \frac{f}{2m} t^2, \qquad
          z(t) = v\sin\alpha\,t - \frac{g}{2} t^2

The ball lands when it returns to ``z = 0``: ``t^* = 2 v \sin\alpha / g``, at
``x^* = v\cos\alpha\,t^* + f t^{*2} / (2m)``. Reward ``-20 (x^* - d)^2``; :meth:`CannonTask.cost`
returns ``20 (x^* - d)^2``. Parameters outside their bounds are clipped to them (as the episode
loop clips controls) unless ``clip=False``. Several ``(alpha, v)`` hit the same target, so the
cost is multi-modal in ``w``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.tasks.options import check_interval


@dataclass(eq=False)
class CannonTask:
    """The cannon toy task (ch. 10.5), vectorised over batches of contexts and parameters.

    Parameters
    ----------
    mass : float
        Ball mass [kg] (1).
    gravity : float
        [m/s^2] (9.81).
    weight : float
        Cost factor (20).
    distance_range, wind_range : tuple of float
        Context bounds [m], [N].
    angle_range, speed_range : tuple of float
        Parameter bounds [rad], [m/s].
    """

    mass: float = 1.0
    gravity: float = 9.81
    weight: float = 20.0
    distance_range: tuple[float, float] = (0.0, 10.0)
    wind_range: tuple[float, float] = (0.0, 1.0)
    angle_range: tuple[float, float] = (0.0, np.pi / 2)
    speed_range: tuple[float, float] = (0.0, 10.0)
    name: str = field(default="cannon", init=False)

    def __post_init__(self) -> None:
        if not (self.mass > 0 and self.gravity > 0 and self.weight >= 0):
            raise ConfigError("cannon needs mass > 0, gravity > 0 and weight >= 0")
        for key in ("distance_range", "wind_range", "angle_range", "speed_range"):
            check_interval(f"cannon {key}", getattr(self, key))

    @property
    def context_dim(self) -> int:
        """``s^0 = [d, f]``."""
        return 2

    @property
    def param_dim(self) -> int:
        """``w = [alpha, v]``."""
        return 2

    @property
    def context_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Bounds of ``[d, f]``."""
        return (np.array([self.distance_range[0], self.wind_range[0]]),
                np.array([self.distance_range[1], self.wind_range[1]]))

    @property
    def param_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Bounds of ``[alpha, v]``."""
        return (np.array([self.angle_range[0], self.speed_range[0]]),
                np.array([self.angle_range[1], self.speed_range[1]]))

    def sample_context(self, rng: np.random.Generator, n: int | None = None) -> FloatArray:
        """Uniform contexts: shape (2,) or (n, 2)."""
        lo, hi = self.context_bounds
        return rng.uniform(lo, hi) if n is None else rng.uniform(lo, hi, size=(int(n), 2))

    def _inputs(
        self, context: ArrayLike, params: ArrayLike, clip: bool
    ) -> tuple[FloatArray, FloatArray]:
        ctx = check_array("context", context)
        par = check_array("params", params)
        if ctx.shape[-1:] != (2,) or ctx.ndim > 2:
            raise ConfigError(f"context must have shape (2,) or (N, 2), got {ctx.shape}")
        if par.shape[-1:] != (2,) or par.ndim > 2:
            raise ConfigError(f"params must have shape (2,) or (N, 2), got {par.shape}")
        try:
            ctx, par = np.broadcast_arrays(ctx, par)
        except ValueError as exc:
            raise ConfigError(
                f"context {ctx.shape} and params {par.shape} do not broadcast"
            ) from exc
        if clip:
            lo, hi = self.param_bounds
            par = np.clip(par, lo, hi)
        return ctx, par

    def flight_time(self, params: ArrayLike, clip: bool = True) -> FloatArray:
        """``t^* = 2 v sin(alpha) / g`` [s], shape (...)."""
        _, par = self._inputs(np.zeros(2), params, clip)
        return 2.0 * par[..., 1] * np.sin(par[..., 0]) / self.gravity

    def impact_position(
        self, context: ArrayLike, params: ArrayLike, clip: bool = True
    ) -> FloatArray:
        """``x^*`` [m] for contexts (..., 2) and parameters (..., 2), shape (...)."""
        ctx, par = self._inputs(context, params, clip)
        alpha, v, wind = par[..., 0], par[..., 1], ctx[..., 1]
        t_star = 2.0 * v * np.sin(alpha) / self.gravity
        return v * np.cos(alpha) * t_star + 0.5 * wind / self.mass * t_star**2

    def cost(self, context: ArrayLike, params: ArrayLike, clip: bool = True) -> FloatArray | float:
        """``20 (x^* - d)^2``; a float for single inputs, else shape (N,)."""
        ctx, _ = self._inputs(context, params, clip)
        miss = self.impact_position(context, params, clip) - ctx[..., 0]
        out = self.weight * miss**2
        return float(out) if np.ndim(out) == 0 else out

    def reward(
        self, context: ArrayLike, params: ArrayLike, clip: bool = True
    ) -> FloatArray | float:
        """``-cost`` (the thesis' reward)."""
        c = self.cost(context, params, clip)
        return -c

    def trajectory(self, context: ArrayLike, params: ArrayLike, n_points: int = 50) -> FloatArray:
        """Ball positions ``(x, z)`` at ``n_points`` times in ``[0, t^*]``, shape (n_points, 2)."""
        ctx, par = self._inputs(context, params, True)
        if ctx.ndim != 1:
            raise ConfigError("trajectory takes one context and one parameter vector")
        alpha, v, wind = par[0], par[1], ctx[1]
        t = np.linspace(0.0, 2.0 * v * np.sin(alpha) / self.gravity, n_points)
        x = v * np.cos(alpha) * t + 0.5 * wind / self.mass * t**2
        z = v * np.sin(alpha) * t - 0.5 * self.gravity * t**2
        return np.stack([x, z], axis=1)
