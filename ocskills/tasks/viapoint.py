r"""One-dimensional via-point task of ch. 8.3.1.

A point mass with acceleration control, ``x = [phi, phi_dot]``, ``phi_ddot = u``, starts at
``x_0 = [0, 0]``, must pass the via-point ``g_v`` at ``t_v = 300 ms`` and reach ``g_T`` with zero
velocity at ``T = 0.5 s``. Extrinsic cost (ch. 8.3.1):

.. math:: C(\tau) = 10^4 (\dot\phi_T^2 + 10 (g_T - \phi_T)^2)
          + 10^5 (g_v - \phi_{t_v})^2 + 5\,dt\,10^{-1} \sum_{t=0}^{T-1} u_t^2

Discretisation: exact zero-order hold, ``phi' = phi + dt phi_dot + dt^2 u / 2``,
``phi_dot' = phi_dot + dt u`` (RK4 of the double integrator with ``u`` held over the step is
exactly this). With ``dt = 10 ms`` there are 50 steps; ``phi_{t_v}`` is ``x_30`` (the state after
30 steps, t = 0.3 s) and ``phi_T`` is ``x_50``. The energy term sums the 50 applied (noisy)
controls ``u_0 .. u_49``. The control noise is ``sigma = 20`` [m/s^2]; the thesis gives no
control bounds, so the controls are unbounded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.records import Trajectory
from ocskills.core.shapes import FloatArray
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.base import EpisodicTask, symmetric_bounds
from ocskills.tasks.fields import point_mass_field
from ocskills.tasks.options import check_nonnegative, duration_steps


@dataclass(eq=False)
class ViaPointTask(EpisodicTask):
    """The via-point task (ch. 8.3.1); defaults are the thesis' values.

    Parameters
    ----------
    via_point : float
        ``g_v`` [m] (thesis: -0.2).
    via_time : float
        ``t_v`` [s] (thesis: 0.3); must be a multiple of ``dt`` inside the episode.
    target : float
        ``g_T`` [m] (thesis: 1; the generalization experiments use 0.5 .. 1.5).
    duration : float
        ``T`` [s] (thesis: 0.5).
    dt : float
        Time step [s] (thesis: 0.01).
    noise_std : float
        Control noise ``sigma`` [m/s^2] (thesis: 20).
    x0 : tuple of float
        Initial state ``[phi, phi_dot]`` (thesis: [0, 0]).
    """

    via_point: float = -0.2
    via_time: float = 0.3
    target: float = 1.0
    duration: float = 0.5
    dt: float = 0.01
    noise_std: float = 20.0
    x0: tuple[float, float] = (0.0, 0.0)
    name: str = field(default="viapoint-1d", init=False)
    _dyn: OdeDynamics = field(init=False, repr=False)
    #: ``T / dt`` steps (50).
    horizon_steps: int = field(init=False)
    via_index: int = field(init=False)

    def __post_init__(self) -> None:
        for key in ("via_point", "target"):
            if not np.isfinite(getattr(self, key)):
                raise ConfigError(f"via-point option {key} must be finite")
        check_nonnegative(self, "noise_std")
        self.horizon_steps = duration_steps("duration", self.duration, self.dt)
        self.via_index = duration_steps("via_time", self.via_time, self.dt)
        if self.via_index > self.horizon_steps:
            raise ConfigError(f"via_time must lie in (0, duration], got {self.via_time} s")
        if len(self.x0) != 2 or not np.all(np.isfinite(self.x0)):
            raise ConfigError(f"x0 must be two finite numbers [phi, phi_dot], got {self.x0}")
        self._dyn = OdeDynamics(point_mass_field(1, 1.0), 2, 1, self.dt, "rk4", name="viapoint")

    # -- Task protocol ---------------------------------------------------------------------
    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Unbounded (the thesis gives no limits)."""
        return symmetric_bounds(np.inf, 1)

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """``x_0`` (thesis: [0, 0])."""
        return np.array(self.x0, dtype=np.float64)

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``5 dt 1e-1 u_t^2`` plus ``1e5 (g_v - phi_t)^2`` at the via-point step ``t_v / dt``."""
        cost = 5.0 * self.dt * 1e-1 * float(np.sum(np.square(u)))
        if t == self.via_index:
            cost += 1e5 * (self.via_point - float(x[0])) ** 2
        return cost

    def final_cost(self, x: FloatArray) -> float:
        """``1e4 (phi_dot_T^2 + 10 (g_T - phi_T)^2)`` (and the via-point term if ``t_v = T``)."""
        cost = 1e4 * (float(x[1]) ** 2 + 10.0 * (self.target - float(x[0])) ** 2)
        if self.via_index == self.horizon_steps:
            cost += 1e5 * (self.via_point - float(x[0])) ** 2
        return cost

    def extrinsic_cost(self, trajectory: Trajectory) -> float:
        """``C(tau)`` of ch. 8.3.1 on a full episode (see the module docstring).

        Raises
        ------
        ConfigError
            If the trajectory does not span the whole horizon.
        """
        if trajectory.n_steps != self.horizon_steps:
            raise ConfigError(
                f"the via-point cost needs a full episode of {self.horizon_steps} steps, got "
                f"{trajectory.n_steps}"
            )
        return viapoint_cost(
            trajectory.states, trajectory.controls, self.via_point, self.via_index, self.target,
            self.dt,
        )


def viapoint_cost(
    states: FloatArray, controls: FloatArray, via_point: float, via_index: int, target: float,
    dt: float,
) -> float:
    """Extrinsic cost of ch. 8.3.1 for ``states`` (T+1, 2) and ``controls`` (T, 1)."""
    phi_t, phid_t = float(states[-1, 0]), float(states[-1, 1])
    return float(
        1e4 * (phid_t**2 + 10.0 * (target - phi_t) ** 2)
        + 1e5 * (via_point - float(states[via_index, 0])) ** 2
        + 5.0 * dt * 1e-1 * float(np.sum(np.square(controls)))
    )
