r"""The DMP as a policy: a desired trajectory followed by a tracking controller (ch. 5.2.6).

:class:`DmpPolicy` integrates the DMP once
(:func:`~ocskills.movement.dmp.integration.dmp_rollout`) to get ``y_t, yd_t, ydd_t`` and tracks
it. The default tracker is the decoupled PD law of the thesis'
appendix of ch. 8,

.. math:: u_t = \ddot q_{des} = \operatorname{diag}(k_{pos})(y_t - q_t)
          + \operatorname{diag}(k_{vel})(\dot y_t - \dot q_t) \;[+\, \ddot y_t],

which *is* the control of a system whose control is the acceleration (the 1-D via-point point
mass). For torque-controlled robots pass a ``tracker`` factory, e.g. the inverse dynamics or the
torque-constrained QP controllers of :mod:`ocskills.control.tracking.controllers` /
``control.id_qp``::

    tracker = lambda traj, k_pos, k_vel: ConstrainedInverseDynamicsPolicy(
        model, traj, k_pos, k_vel, u_min, u_max, feedforward=False)

The linear-in-parameters Gaussian policy view (thesis ch. 5.2.1): the desired acceleration is
an action ``a ~ N(Phi(s) w + k, Sigma_a)`` with features and offset (per DoF ``d``)

.. math:: \Phi(s) = \frac{\Psi(s) s}{\tau^2 \sum_i \Psi_i(s)}, \qquad
          k = \alpha_z (\beta_z (g - y) - z) / \tau^2 \;
          [-\, \alpha_z \beta_z (g - y_0) s / \tau^2 \text{ (pastor)}], \quad z = \tau \dot y;

for the schaal form the features of DoF ``d`` carry the factor ``g_d - y0_d``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.tracking.controllers import DesiredTrajectory, pd_acceleration, split_state
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.protocols import Policy
from ocskills.core.shapes import FloatArray, broadcast_vector, check_array
from ocskills.movement.dmp.integration import DmpTrajectory, dmp_rollout
from ocskills.movement.dmp.parameters import DmpParameters
from ocskills.movement.dmp.primitive import DmpConfig, _check_dt, forcing_features, phase

#: Builds the tracking controller from the desired trajectory and the gains (n_dofs,) each.
TrackerFactory = Callable[[DesiredTrajectory, FloatArray, FloatArray], Policy]


def policy_features(
    t: float, y: ArrayLike, yd: ArrayLike, start: ArrayLike, goal: ArrayLike, config: DmpConfig
) -> tuple[FloatArray, FloatArray]:
    """Features ``Phi`` (n_dofs, K) and offset ``k`` (n_dofs,) of ``a = Phi w + k``.

    The mean desired acceleration [unit/s^2] of DoF ``d`` is ``Phi[d] . w_d + k[d]`` at time
    ``t`` [s] (phase ``s(t)``) and DMP state ``y, yd`` (n_dofs,); equal to
    :func:`~ocskills.movement.dmp.primitive.acceleration` of the transformation system.
    """
    y0 = check_array("start", start, ndim=1)
    n = y0.size
    g = check_array("goal", goal, (n,))
    ya, yda = check_array("y", y, (n,)), check_array("yd", yd, (n,))
    tau, az, bz = config.tau, config.alpha_z, config.beta_z
    s = float(phase(t, config.alpha_s, tau))
    phi = forcing_features(s, config.centers, config.widths) / tau**2
    scale = g - y0 if config.form == "schaal" else np.ones(n)
    k = az * (bz * (g - ya) - tau * yda) / tau**2
    if config.form == "pastor":
        k = k - az * bz * (g - y0) * s / tau**2
    return scale[:, None] * phi[None, :], k


class DmpGaussianPolicy:
    """The stochastic acceleration policy ``pi(a | s; w) = N(a | Phi(s) w + k, Sigma_a)``.

    Parameters
    ----------
    config : DmpConfig
        DMP constants and form.
    weights : array_like, shape (n_dofs, n_basis)
        ``w``.
    start, goal : array_like, shape (n_dofs,)
        ``y0``, ``g``.
    noise_std : float or array_like, shape (n_dofs,)
        ``Sigma_a = diag(noise_std^2)`` [unit/s^2].
    """

    def __init__(self, config: DmpConfig, weights: ArrayLike, start: ArrayLike, goal: ArrayLike,
                 noise_std: ArrayLike = 0.0) -> None:
        w = check_array("weights", weights, ndim=2)
        if w.shape[1] != config.n_basis:
            raise ShapeError("weights", (None, config.n_basis), w.shape)
        n = w.shape[0]
        self.config, self.weights = config, w
        self.start, self.goal = check_array("start", start, (n,)), check_array("goal", goal, (n,))
        std = broadcast_vector("noise_std", noise_std, n, finite=False).copy()
        if not np.all(np.isfinite(std)) or np.any(std < 0):
            raise ConfigError(f"noise_std must be finite and >= 0, got {noise_std!r}")
        self.noise_std = std

    def mean(self, t: float, y: ArrayLike, yd: ArrayLike) -> FloatArray:
        """Mean action ``Phi(s) w + k`` (n_dofs,) [unit/s^2]."""
        phi, k = policy_features(t, y, yd, self.start, self.goal, self.config)
        return np.asarray(np.sum(phi * self.weights, axis=1) + k)

    def sample(self, t: float, y: ArrayLike, yd: ArrayLike, rng: np.random.Generator) -> FloatArray:
        """A draw ``a ~ N(mean, Sigma_a)`` (n_dofs,)."""
        return self.mean(t, y, yd) + self.noise_std * rng.standard_normal(self.noise_std.size)

    def log_prob(self, a: ArrayLike, t: float, y: ArrayLike, yd: ArrayLike) -> float:
        """``log N(a | mean, Sigma_a)``; needs ``noise_std > 0``."""
        if np.any(self.noise_std <= 0):
            raise ConfigError("log_prob needs noise_std > 0 on every DoF")
        r = (check_array("a", a, self.noise_std.shape) - self.mean(t, y, yd)) / self.noise_std
        return float(-0.5 * r @ r - np.sum(np.log(self.noise_std)) - 0.5 * r.size
                     * np.log(2 * np.pi))


class AccelerationPD:
    """``u_t = diag(k_pos)(y_t - q_t) + diag(k_vel)(yd_t - qd_t) [+ ydd_t]`` on ``x = [q, qd]``.

    The PD law of the thesis' appendix of ch. 8 for the desired accelerations; the control
    itself when the control is the acceleration.
    """

    def __init__(self, trajectory: DesiredTrajectory, k_pos: FloatArray, k_vel: FloatArray,
                 feedforward: bool = False) -> None:
        if feedforward and trajectory.ydd is None:
            raise ConfigError("feedforward needs desired accelerations (trajectory.ydd)")
        self.trajectory, self.k_pos, self.k_vel = trajectory, k_pos, k_vel
        self.feedforward = bool(feedforward)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Control (n_dofs,) at state ``x = [q, qd]`` (2 n_dofs,) and step ``t``."""
        q, qd = split_state(x, self.trajectory.n_q)
        y, yd, ydd = self.trajectory.at(t)
        return pd_acceleration(q, qd, y, yd, self.k_pos, self.k_vel,
                               ydd if self.feedforward else None)


class DmpPolicy:
    """A DMP-generated desired trajectory tracked by a feedback controller (``act(x, t)``).

    Parameters
    ----------
    config : DmpConfig
        DMP constants and form.
    parameters : DmpParameters
        Weights (n_dofs, n_basis) and gains ``k_pos``, ``k_vel`` (n_dofs,).
    start, goal : array_like, shape (n_dofs,)
        ``y0`` and ``g`` (may differ from a demonstration's: run-time generalization).
    dt : float
        Control step [s]; the DMP is integrated with the same step.
    n_steps : int, optional
        Steps of the desired trajectory (default ``round(config.duration / dt)``); later steps
        hold its last sample.
    start_yd : array_like, shape (n_dofs,), optional
        Initial DMP velocity (default zero).
    tracker : callable, optional
        ``tracker(desired, k_pos, k_vel) -> Policy``; default :class:`AccelerationPD`.
    feedforward : bool
        Add ``ydd_t`` in the default tracker (the thesis does not).
    method, substeps
        DMP integration (see :func:`~ocskills.movement.dmp.integration.dmp_step`).
    weight_noise : array_like, shape (n_steps, n_dofs, n_basis), optional
        Step-based exploration noise on the weights (see
        :func:`~ocskills.movement.dmp.integration.dmp_rollout`); the ``with_*`` copies keep it.

    Attributes
    ----------
    desired : DmpTrajectory
        The integrated DMP.
    trajectory : DesiredTrajectory
        The same as the tracking controllers' input.
    tracker : Policy
        The tracking controller.
    """

    def __init__(
        self,
        config: DmpConfig,
        parameters: DmpParameters,
        start: ArrayLike,
        goal: ArrayLike,
        dt: float,
        n_steps: int | None = None, *, start_yd: ArrayLike | None = None,
        tracker: TrackerFactory | None = None, feedforward: bool = False,
        method: str = "euler", substeps: int = 1, weight_noise: ArrayLike | None = None,
    ) -> None:
        if parameters.n_basis != config.n_basis:
            raise ShapeError("parameters.weights", (parameters.n_dofs, config.n_basis),
                             parameters.weights.shape)
        dt = _check_dt(dt)
        steps = max(1, round(config.duration / dt)) if n_steps is None else n_steps
        self.config, self.parameters, self.dt = config, parameters, float(dt)
        self._options: dict[str, Any] = dict(
            n_steps=n_steps, start_yd=start_yd, tracker=tracker, feedforward=feedforward,
            method=method, substeps=substeps, weight_noise=weight_noise)
        self.desired: DmpTrajectory = dmp_rollout(
            parameters.weights, start, goal, config, dt, steps, start_yd, method, substeps,
            weight_noise)
        self.start = self.desired.y[0].copy()
        self.goal = check_array("goal", goal, (parameters.n_dofs,))
        self.trajectory = DesiredTrajectory(self.desired.y, self.desired.yd, self.desired.ydd)
        self.tracker: Policy = (
            AccelerationPD(self.trajectory, parameters.k_pos, parameters.k_vel, feedforward)
            if tracker is None else tracker(self.trajectory, parameters.k_pos, parameters.k_vel)
        )

    @classmethod
    def from_vector(
        cls,
        theta: ArrayLike,
        config: DmpConfig,
        n_dofs: int,
        start: ArrayLike,
        goal: ArrayLike,
        dt: float,
        **options: Any,
    ) -> DmpPolicy:
        """The policy of ``theta = [w_1..w_D, k_pos, k_vel]`` (bounds of Table 8.3 checked)."""
        params = DmpParameters.from_vector(theta, n_dofs, config.n_basis)
        return cls(config, params, start, goal, dt, **options)

    @property
    def n_dofs(self) -> int:
        """Number of DoFs."""
        return self.parameters.n_dofs

    def with_goal(self, goal: ArrayLike) -> DmpPolicy:
        """The same primitive towards a new goal ``g`` (n_dofs,)."""
        return DmpPolicy(self.config, self.parameters, self.start, goal, self.dt, **self._options)

    def with_start(self, start: ArrayLike) -> DmpPolicy:
        """The same primitive from a new start ``y0`` (n_dofs,)."""
        return DmpPolicy(self.config, self.parameters, start, self.goal, self.dt, **self._options)

    def with_parameters(self, parameters: DmpParameters) -> DmpPolicy:
        """The same primitive with other weights and gains."""
        return DmpPolicy(self.config, parameters, self.start, self.goal, self.dt,
                         **self._options)

    def with_config(self, **changes: Any) -> DmpPolicy:
        """The same primitive with changed constants, e.g. ``tau`` (``dataclasses.replace``)."""
        return DmpPolicy(dataclasses.replace(self.config, **changes), self.parameters,
                         self.start, self.goal, self.dt, **self._options)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Control (n_u,) of the tracker at state ``x = [q, qd]`` and step ``t``."""
        return self.tracker.act(x, t)
