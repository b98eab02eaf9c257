r"""Via-point intrinsic cost of Planning Movement Primitives, eqs. (8.2)-(8.4).

The movement of ``T`` steps (time step ``dt`` [s]) is split into ``N`` phases with durations
``d^{[i]}`` [s]; the last phase ends at ``T``. In phase ``i`` the cost is (eq. (8.3), no 1/2)

.. math:: l(x_t, u_t, t; \theta) = (x_t - g^{[i]})^T R^{[i]} (x_t - g^{[i]})
          + u_t^T H^{[i]} u_t, \qquad
          R^{[i]} = \operatorname{diag}(e^{r^{[i]}}), \; H^{[i]} = \operatorname{diag}(e^{h^{[i]}}),

and at the end of each phase (the via-point step) the state cost is multiplied by ``1 / dt``.
``g^{[i]}`` is a state: its positions are given, its velocities are fixed to zero (ch. 8.2.2).
The parameters (eq. (8.4)) are ``theta = [d^{[1]}, g^{[1]}, r^{[1]}, h^{[1]}, ..., d^{[N]},
g^{[N]}, r^{[N]}, h^{[N]}]``; the thesis fixes ``g^{[N]}`` and ``d^{[N]}`` (the final state and
the horizon are known), see :meth:`ViaPointCost.from_theta`.

Time indexing. Phase ``i`` (1-based) covers the steps ``e_{i-1} < t <= e_i`` with ``e_0 = 0``
and ``e_i = rint(sum_{j<=i} d^{[j]} / dt)`` (end times are rounded to the nearest step; ties
go to the even step, as ``numpy.rint``). Step ``t`` is the state ``x_t`` at time ``t dt`` and
the control ``u_t`` applied after it; step 0 (whose state is fixed, but whose control is not)
belongs to phase 1. The via-point steps ``e_i`` carry the factor ``1/dt``; ``e_N = T`` is the
final cost ``l_T(x_T) = (x_T - g^{[N]})^T R^{[N]} (x_T - g^{[N]}) / dt`` (there is no ``u_T``).
Every phase must cover at least one step.

``running_state_cost=False`` drops the state term of eq. (8.3) *inside* the phases and keeps it
only at the via-point steps (still with the ``1/dt`` factor); the control term stays at every
step. This is not the thesis' text but what its via-point results imply: with it the PMP read
off the extrinsic cost of ch. 8.3.1 *is* the LQG optimum, as ch. 8.3.1 says it is, while with
the running state cost it is not (README, "Movement primitives").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.base import CostBase
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray, IntArray


@dataclass(frozen=True)
class ViaPointPhases:
    """The phases of a via-point cost, in steps.

    Attributes
    ----------
    ends : ndarray of int, shape (N,)
        Via-point steps ``e_1 < ... < e_N = T``.
    goals : ndarray, shape (N, n_x)
        State references ``g^{[i]}`` (zero velocities for position goals).
    precisions : ndarray, shape (N, n_x)
        Diagonals of ``R^{[i]}`` (without the ``1/dt`` factor).
    control_costs : ndarray, shape (N, n_u)
        Diagonals of ``H^{[i]}``.
    durations : ndarray, shape (N,)
        Phase durations ``d^{[i]}`` [s] as given (before rounding).
    dt : float
        Planning time step [s].
    """

    ends: IntArray
    goals: FloatArray
    precisions: FloatArray
    control_costs: FloatArray
    durations: FloatArray
    dt: float

    @property
    def horizon(self) -> int:
        """``T = e_N``."""
        return int(self.ends[-1])

    def phase_of_step(self) -> IntArray:
        """0-based phase index of every step ``t = 0 .. T``, shape (T + 1,)."""
        return np.searchsorted(self.ends, np.arange(self.horizon + 1), side="left")


def _state_goals(goals: FloatArray, n_x: int) -> FloatArray:
    n_q = goals.shape[1]
    if n_q == n_x:
        return goals.copy()
    if 2 * n_q == n_x:
        return np.concatenate([goals, np.zeros_like(goals)], axis=1)
    raise ShapeError("goals", (goals.shape[0], n_x // 2), goals.shape)


def _phase_ends(durations: FloatArray, n_phases: int, dt: float, horizon: int) -> IntArray:
    if durations.shape[0] not in (n_phases - 1, n_phases):
        raise ShapeError("durations", (n_phases - 1,), durations.shape)
    if np.any(durations <= 0):
        i = int(np.flatnonzero(durations <= 0)[0])
        raise ConfigError(f"durations[{i}] = {durations[i]:g} s; every phase duration must be > 0")
    ends = np.rint(np.cumsum(durations) / dt).astype(np.int64)
    if ends.shape[0] == n_phases - 1:
        if ends.size and ends[-1] >= horizon:
            raise ConfigError(
                f"the first {n_phases - 1} phase durations sum to {durations.sum():g} s "
                f"(step {ends[-1]}), which does not leave the last phase inside the horizon "
                f"T dt = {horizon * dt:g} s; they must sum to less than {(horizon - 0.5) * dt:g} s"
            )
        ends = np.append(ends, horizon)
    elif ends[-1] != horizon:
        raise ConfigError(
            f"the {n_phases} phase durations sum to {durations.sum():g} s (step {ends[-1]}), "
            f"but the last phase must end at the horizon T dt = {horizon * dt:g} s (step {horizon})"
        )
    steps = np.diff(np.concatenate([[0], ends]))
    if np.any(steps < 1):
        i = int(np.flatnonzero(steps < 1)[0])
        raise ConfigError(
            f"phase {i + 1} covers {steps[i]} steps after rounding to dt = {dt:g} s; "
            "every phase must cover at least one step"
        )
    return ends


class ViaPointCost(CostBase):
    """Via-point cost of eq. (8.3) with the ``1/dt`` factor at each via-point (a TrajectoryCost).

    Parameters
    ----------
    goals : array_like, shape (N, n_q) or (N, n_x)
        Via-point positions (velocities fixed to zero, ``n_x = 2 n_q``) or full states.
    precisions : array_like, shape (N, n_x)
        Diagonals of ``R^{[i]}`` (``>= 0``; ``exp(r^{[i]})`` in the thesis).
    control_costs : array_like, shape (N, n_u)
        Diagonals of ``H^{[i]}`` (``> 0``; ``exp(h^{[i]})``).
    durations : array_like, shape (N - 1,) or (N,)
        Phase durations [s]; with ``N - 1`` entries the last phase takes the rest of the
        horizon, with ``N`` they must end exactly at ``T`` (after rounding to steps).
    dt : float
        Planning time step [s].
    horizon : int
        Number of control steps ``T``.

    Raises
    ------
    ConfigError
        Negative precisions, non-positive control costs or durations, durations that exceed the
        horizon, phases shorter than one step, ``dt <= 0``.
    ShapeError / NonFiniteError
        Arrays of the wrong shape or with NaN.
    """

    def __init__(
        self,
        goals: ArrayLike,
        precisions: ArrayLike,
        control_costs: ArrayLike,
        durations: ArrayLike,
        dt: float,
        horizon: int,
        running_state_cost: bool = True,
    ) -> None:
        if not isinstance(running_state_cost, bool):
            raise ConfigError(
                f"running_state_cost must be True or False, got {running_state_cost!r}"
            )
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
        if not np.isfinite(dt) or dt <= 0:
            raise ConfigError(f"dt must be a positive time step [s], got {dt!r}")
        Rp = check_array("precisions", precisions, ndim=2)
        N, n_x = Rp.shape
        if N < 1:
            raise ConfigError("a via-point cost needs at least one phase")
        Hc = check_array("control_costs", control_costs, (N, None))
        g = check_array("goals", goals, (N, None))
        d = check_array("durations", np.atleast_1d(np.asarray(durations, dtype=np.float64)),
                        ndim=1)
        if np.any(Rp < 0):
            i, j = np.argwhere(Rp < 0)[0]
            raise ConfigError(
                f"precisions[{i}, {j}] = {Rp[i, j]:g}: R must be positive semi-definite "
                "(diagonal entries >= 0)"
            )
        if np.any(Hc <= 0):
            i, j = np.argwhere(Hc <= 0)[0]
            raise ConfigError(
                f"control_costs[{i}, {j}] = {Hc[i, j]:g}: H must be positive definite "
                "(diagonal entries > 0)"
            )
        T = int(horizon)
        ends = _phase_ends(d, N, float(dt), T)
        if d.shape[0] == N - 1:
            d = np.append(d, T * dt - d.sum())
        self.phases = ViaPointPhases(
            ends=ends, goals=_state_goals(g, n_x), precisions=Rp.copy(),
            control_costs=Hc.copy(), durations=d, dt=float(dt),
        )
        phase = self.phases.phase_of_step()
        #: per-step reference ``g_t`` (T + 1, n_x), diagonal state weights with the ``1/dt``
        #: factors (T + 1, n_x) and diagonal control weights (T, n_u)
        self.x_ref: FloatArray = self.phases.goals[phase]
        self.state_weights: FloatArray = self.phases.precisions[phase]
        if not running_state_cost:
            via = np.zeros(T + 1, dtype=bool)
            via[ends] = True
            self.state_weights[~via] = 0.0
        self.state_weights[ends] /= dt
        self.running_state_cost = running_state_cost
        self.control_weights: FloatArray = self.phases.control_costs[phase[:-1]]
        self._T, self.n_x, self.n_u = T, n_x, Hc.shape[1]

    @classmethod
    def from_log(
        cls,
        goals: ArrayLike,
        log_precisions: ArrayLike,
        log_control_costs: ArrayLike,
        durations: ArrayLike,
        dt: float, horizon: int, running_state_cost: bool = True,
    ) -> ViaPointCost:
        """Build from log-space weights: ``R = diag(exp r)``, ``H = diag(exp h)`` per phase.

        ``log_precisions`` has shape (N, n_x), ``log_control_costs`` (N, n_u); the other
        arguments are those of :class:`ViaPointCost`.
        """
        r = check_array("log_precisions", log_precisions, ndim=2)
        h = check_array("log_control_costs", log_control_costs, ndim=2)
        return cls(goals, np.exp(r), np.exp(h), durations, dt, horizon, running_state_cost)

    @staticmethod
    def theta_size(n_phases: int, n_q: int, n_u: int, fixed_final: bool = True) -> int:
        """Length of ``theta`` (eq. (8.4)); ``fixed_final`` drops ``d^{[N]}`` and ``g^{[N]}``."""
        block = 1 + 3 * n_q + n_u
        return n_phases * block - (1 + n_q if fixed_final else 0)

    @classmethod
    def from_theta(
        cls,
        theta: ArrayLike,
        *,
        n_q: int,
        n_u: int,
        dt: float,
        horizon: int,
        final_goal: ArrayLike | None = None,
        running_state_cost: bool = True,
    ) -> ViaPointCost:
        """Build from the parameter vector of eq. (8.4) (positions, log weights, ``n_x = 2 n_q``).

        Parameters
        ----------
        theta : array_like
            ``[d^{[1]}, g^{[1]} (n_q), r^{[1]} (2 n_q), h^{[1]} (n_u), ...]``. Without
            ``final_goal`` all ``N`` blocks are present and the durations must end at ``T``;
            with ``final_goal`` (the thesis' learned parameters) the last block is only
            ``[r^{[N]}, h^{[N]}]`` and the last phase takes the rest of the horizon.
        n_q, n_u : int
            Number of positions and controls.
        dt, horizon
            As in :class:`ViaPointCost`.
        final_goal : array_like, shape (n_q,), optional
            The fixed ``g^{[N]}``.
        running_state_cost : bool
            As in :class:`ViaPointCost` (module docstring).

        Raises
        ------
        ShapeError
            ``theta`` has a length no number of phases gives; the message lists valid lengths.
        """
        th = check_array("theta", theta, ndim=1)
        n_x = 2 * n_q
        block = 1 + n_q + n_x + n_u
        fixed = final_goal is not None
        rest = th.size - (n_x + n_u if fixed else 0)
        n_full = rest // block
        if rest < 0 or rest % block or (not fixed and n_full < 1):
            valid = [cls.theta_size(n, n_q, n_u, fixed) for n in (1, 2, 3)]
            raise ShapeError(f"theta (valid lengths {valid}, ...)", (valid[1],), th.shape)
        blocks = th[: n_full * block].reshape(n_full, block)
        d = blocks[:, 0]
        g = blocks[:, 1 : 1 + n_q]
        r = blocks[:, 1 + n_q : 1 + n_q + n_x]
        h = blocks[:, 1 + n_q + n_x :]
        if final_goal is not None:
            gN = check_array("final_goal", final_goal, (n_q,))
            tail = th[n_full * block :]
            g = np.vstack([g, gN])
            r = np.vstack([r, tail[:n_x]])
            h = np.vstack([h, tail[n_x:]])
        return cls.from_log(g, r, h, d, dt, horizon, running_state_cost)

    def to_theta(self, fixed_final: bool = True) -> FloatArray:
        """The parameter vector of eq. (8.4) (inverse of :meth:`from_theta`; positions only)."""
        ph = self.phases
        n_q = self.n_x // 2
        parts = [
            np.concatenate([[ph.durations[i]], ph.goals[i, :n_q], np.log(ph.precisions[i]),
                            np.log(ph.control_costs[i])])
            for i in range(len(ph.ends))
        ]
        if fixed_final:
            parts[-1] = parts[-1][1 + n_q :]
        return np.concatenate(parts)

    def aico_terms(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The cost in AICO's form ``x^T R_t x - 2 r_t^T x + u^T H_t u + const`` (eq. (8.13)).

        Returns
        -------
        R : ndarray, shape (T + 1, n_x, n_x)
            ``diag`` of :attr:`state_weights` (with the ``1/dt`` factors).
        r : ndarray, shape (T + 1, n_x)
            ``R_t g_t``.
        H : ndarray, shape (T, n_u, n_u)
            ``diag`` of :attr:`control_weights`.
        """
        R = self.state_weights[:, :, None] * np.eye(self.n_x)
        H = self.control_weights[:, :, None] * np.eye(self.n_u)
        return R, self.state_weights * self.x_ref, H

    def values(self, X: ArrayLike, U: ArrayLike) -> FloatArray:
        """Per-step costs, shape (T + 1,)."""
        Xa, Ua = self._check(X, U)
        out = np.sum(self.state_weights * (Xa - self.x_ref) ** 2, axis=1)
        out[:-1] += np.sum(self.control_weights * Ua**2, axis=1)
        return out

    def quadratize(self, X: ArrayLike, U: ArrayLike) -> QuadraticModel:
        """Exact derivatives (the cost is quadratic); diagonal Hessians, ``l_ux = 0``."""
        Xa, Ua = self._check(X, U)
        eye_x, eye_u = np.eye(self.n_x), np.eye(self.n_u)
        return QuadraticModel(
            value=self.values(Xa, Ua),
            lx=2.0 * self.state_weights * (Xa - self.x_ref),
            lu=2.0 * self.control_weights * Ua,
            lxx=2.0 * self.state_weights[:, :, None] * eye_x,
            luu=2.0 * self.control_weights[:, :, None] * eye_u,
            lux=np.zeros((self._T, self.n_u, self.n_x)),
        )


def straight_line_initialization(
    x0: ArrayLike,
    phases: ViaPointPhases | ViaPointCost,
    dt: float | None = None,
    *,
    consistent_velocities: bool = False,
) -> FloatArray:
    """The direct path from ``x_0`` through the via-points (AICO's initial trajectory, ch. 8.2.5).

    States are interpolated linearly in state space between the knots ``(0, x_0)``,
    ``(e_1, g^{[1]})``, ..., ``(e_N, g^{[N]})``.

    Parameters
    ----------
    x0 : array_like, shape (n_x,)
    phases : ViaPointPhases or ViaPointCost
    dt : float, optional
        Time step [s] for ``consistent_velocities`` (default: the phases' ``dt``).
    consistent_velocities : bool
        Replace the velocities (the second half of ``x = [q, qd]``) of ``x_1 .. x_T`` by the
        slope of the position path on each segment, so that ``q_{t+1} - q_t = dt qd_t``
        holds along the straight line for ``t = 1 .. T - 1`` (``x_0`` stays as given).

    Returns
    -------
    ndarray, shape (T + 1, n_x)
    """
    ph = phases.phases if isinstance(phases, ViaPointCost) else phases
    n_x = ph.goals.shape[1]
    x = check_array("x0", x0, (n_x,))
    knots_t = np.concatenate([[0], ph.ends]).astype(np.float64)
    knots_x = np.vstack([x, ph.goals])
    t = np.arange(ph.horizon + 1, dtype=np.float64)
    X = np.column_stack([np.interp(t, knots_t, knots_x[:, j]) for j in range(n_x)])
    if consistent_velocities:
        if n_x % 2:
            raise ConfigError("consistent_velocities needs states x = [q, qd] (even n_x)")
        n_q = n_x // 2
        step = ph.dt if dt is None else float(dt)
        slopes = np.diff(knots_x[:, :n_q], axis=0) / (np.diff(knots_t)[:, None] * step)
        seg = np.searchsorted(ph.ends, t[1:], side="right")  # segment holding [t, t + 1]
        X[1:, n_q:] = slopes[np.minimum(seg, len(ph.ends) - 1)]
    return X
