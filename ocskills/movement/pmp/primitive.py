r"""Planning Movement Primitives (thesis ch. 8.2): an intrinsic cost, planned by AICO.

A PMP maps its parameters ``theta`` (eq. (8.4), :mod:`ocskills.movement.pmp.parameters`) to a
policy in three steps:

1. ``theta -> L(tau; theta)``: the via-point intrinsic cost of eqs. (8.2), (8.3)
   (:class:`~ocskills.movement.pmp.viapoint_cost.ViaPointCost`): ``N`` phases, phase ``i`` ending
   ``d^{[i]}`` after the previous one with the reference ``g^{[i]}`` (zero velocities), the
   precisions ``R^{[i]} = diag(exp r^{[i]})`` (times ``1/dt`` at the via-point) and the control
   costs ``H^{[i]} = diag(exp h^{[i]})``. The final via-point ``g^{[N]}`` is the given target,
   ``d^{[N]}`` the rest of the horizon.
2. AICO (:func:`~ocskills.control.solve.solve` with
   :class:`~ocskills.control.aico.options.AicoOptions`, Algorithm 2 of the ch. 8 appendix)
   minimizes ``L`` on the given :class:`~ocskills.core.protocols.Dynamics` - the known model or
   a learned one (e.g. the LWR model of ch. 8.2.3; this module does not depend on it) -
   starting from the direct path through the via-points (ch. 8.2.5,
   :func:`~ocskills.movement.pmp.viapoint_cost.straight_line_initialization`).
3. The plan's time-varying linear feedback law is the policy (eq. (8.5)),
   ``u_t = O_t x_t + o_t`` (:class:`~ocskills.control.plan.TimeVaryingLinearPolicy`, clipped to
   the control limits).

Generalization (ch. 8.3.1, Fig. 8.5): the same ``theta`` is re-planned for another target
(:meth:`PlanningMovementPrimitive.with_target`); the via-points may be moved with the target
(:func:`shift_via_points`, the "adapted via-point" variant).

AICO's planning noise: the PMP plans with process noise ``Q = 0`` (:data:`PMP_PROCESS_NOISE`,
the default of :data:`PMP_AICO_OPTIONS`) and not with the task's control noise: on a linear
system with the quadratic ``L`` one sweep then gives the deterministic Riccati (LQR) controller,
which by certainty equivalence is also the optimal controller under additive Gaussian control
noise (LQG). Other settings: ``options=pmp_aico_options(process_noise=..., ...)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.aico.info import AicoInfo
from ocskills.control.aico.options import AicoOptions
from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.solve import solve
from ocskills.core.exceptions import ConfigError
from ocskills.core.options import replace_options
from ocskills.core.protocols import Dynamics
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement.pmp.parameters import (
    VIAPOINT_PMP_BOUNDS,
    PmpBounds,
    check_pmp_theta,
    from_unit_cube,
    pmp_factors,
    pmp_parameter_bounds,
    pmp_parameter_names,
    pmp_theta_size,
    to_unit_cube,
)
from ocskills.movement.pmp.viapoint_cost import ViaPointCost, straight_line_initialization

#: AICO process noise of the PMP's planning (see the module docstring).
PMP_PROCESS_NOISE = 0.0
#: AICO settings of a PMP unless given: the defaults with ``process_noise = 0``.
PMP_AICO_OPTIONS = AicoOptions(process_noise=PMP_PROCESS_NOISE)
#: Keys of the keyword form ``aico_options`` that the PMP sets itself.
_RESERVED = frozenset({"X_init", "U_init", "u_low", "u_high"})
#: Keys of the keyword form that are the problem's state bounds.
_STATE_BOUNDS = ("x_low", "x_high")


def pmp_aico_options(**changes: Any) -> AicoOptions:
    """:data:`PMP_AICO_OPTIONS` with some fields changed (e.g. ``compute_beliefs=False``).

    Raises
    ------
    UnknownNameError
        A key that is not a field of :class:`~ocskills.control.aico.options.AicoOptions`
        (a :class:`~ocskills.core.exceptions.ConfigError`).
    ConfigError
        A value out of range.
    """
    return replace_options(PMP_AICO_OPTIONS, changes)


class PlanningMovementPrimitive:
    """A PMP: ``theta -> ViaPointCost -> AICO -> Plan -> policy`` (ch. 8.2).

    Parameters
    ----------
    dynamics : Dynamics
        Discrete dynamics the planner uses (``n_x = 2 n_q``, state ``[q, qd]``).
    x0 : array_like, shape (n_x,)
        Initial state.
    target : array_like, shape (n_q,)
        Final via-point ``g^{[N]}`` (positions; zero final velocity).
    horizon : int
        Number of control steps ``T``.
    dt : float, optional
        Planning time step [s] (default ``dynamics.dt``); phase durations are rounded to it.
    n_phases : int
        Number of via-points ``N`` (thesis: 2).
    bounds : PmpBounds
        Parameter bounds as factors (default Table 8.4; Table 8.7: ``BALANCE_PMP_BOUNDS``).
    u_low, u_high : array_like, shape (n_u,), optional
        Control limits (AICO's torque-limit terms and the policy's clipping).
    x_low, x_high : array_like, shape (n_x,), optional
        State (joint) limits of AICO's joint-limit messages (``-inf``/``inf`` where none).
    options : AicoOptions, optional
        AICO's settings (default :data:`PMP_AICO_OPTIONS`; change fields with
        :func:`pmp_aico_options`).
    aico_options : mapping, optional
        The keyword form: fields of :class:`~ocskills.control.aico.options.AicoOptions` to
        change in :data:`PMP_AICO_OPTIONS`, plus ``x_low``/``x_high``; not with ``options``.
        ``X_init``, ``U_init``, ``u_low`` and ``u_high`` are set by the primitive.
    check_bounds : bool
        Reject parameters outside ``bounds`` (NaN and wrong lengths are always rejected).
    running_state_cost : bool
        Eq. (8.3)'s state cost at every step of a phase (default, the thesis' text) or only at
        the via-points (:mod:`ocskills.movement.pmp.viapoint_cost`).

    Raises
    ------
    ShapeError
        Bad ``x0``/``target`` shapes or a dynamics whose state is not ``[q, qd]`` of the
        bounds' size.
    ConfigError
        Bad horizon, ``dt``, ``n_phases``, both ``options`` and ``aico_options``, reserved or
        unknown keys of ``aico_options`` (:class:`~ocskills.core.exceptions.UnknownNameError`
        names the valid ones), or bad AICO settings.
    """

    def __init__(
        self,
        dynamics: Dynamics,
        x0: ArrayLike,
        target: ArrayLike,
        *,
        horizon: int,
        dt: float | None = None,
        n_phases: int = 2,
        bounds: PmpBounds = VIAPOINT_PMP_BOUNDS,
        u_low: ArrayLike | None = None,
        u_high: ArrayLike | None = None,
        x_low: ArrayLike | None = None,
        x_high: ArrayLike | None = None,
        options: AicoOptions | None = None,
        aico_options: Mapping[str, Any] | None = None,
        check_bounds: bool = True,
        running_state_cost: bool = True,
    ) -> None:
        n_x, n_u = int(dynamics.n_x), int(dynamics.n_u)
        if n_x != bounds.n_x or n_u != bounds.n_u:
            raise ConfigError(
                f"the PMP bounds are for n_x = {bounds.n_x}, n_u = {bounds.n_u}, but the "
                f"dynamics have n_x = {n_x}, n_u = {n_u}"
            )
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
        step = float(dynamics.dt if dt is None else dt)
        if not (np.isfinite(step) and step > 0):
            raise ConfigError(f"dt must be a positive time step [s], got {dt!r}")
        pmp_theta_size(n_phases, bounds.n_q, n_u)
        if options is not None and aico_options is not None:
            raise ConfigError("pass AICO's settings either as options or as aico_options")
        if options is not None and not isinstance(options, AicoOptions):
            raise ConfigError(f"options must be AicoOptions, got {type(options).__name__}")
        if aico_options is not None:
            changes = dict(aico_options)
            clash = sorted(_RESERVED & set(changes))
            if clash:
                raise ConfigError(f"AICO options {clash} are set by the PMP; pass "
                                  "x0/target/limits")
            x_low = changes.pop("x_low", x_low)
            x_high = changes.pop("x_high", x_high)
            options = pmp_aico_options(**changes)
        self.dynamics = dynamics
        self.x0 = check_array("x0", x0, (n_x,))
        self.target = check_array("target", target, (bounds.n_q,))
        self.horizon, self.dt, self.n_phases = int(horizon), step, int(n_phases)
        self.bounds = bounds
        self.n_q, self.n_x, self.n_u = bounds.n_q, n_x, n_u
        self.u_low, self.u_high = u_low, u_high
        self.x_low, self.x_high = x_low, x_high
        self.options = PMP_AICO_OPTIONS if options is None else options
        self.check_bounds = bool(check_bounds)
        self.running_state_cost = running_state_cost
        self.lower, self.upper = pmp_parameter_bounds(bounds, self.n_phases)
        self.names = pmp_parameter_names(self.n_phases, self.n_q, n_u)

    # -- parameters ---------------------------------------------------------------------------
    @property
    def theta_size(self) -> int:
        """Length of ``theta``."""
        return int(self.lower.size)

    def check(self, theta: ArrayLike) -> FloatArray:
        """Validated copy of ``theta`` (see :func:`.pmp_parameters.check_pmp_theta`)."""
        return check_pmp_theta(theta, self.lower, self.upper, self.names, self.check_bounds)

    def to_unit(self, theta: ArrayLike) -> FloatArray:
        """Unit-cube coordinates of ``theta`` (for the policy search)."""
        return to_unit_cube(self.check(theta), self.lower, self.upper)

    def from_unit(self, u: ArrayLike) -> FloatArray:
        """``theta`` of unit-cube coordinates ``u``."""
        return self.check(from_unit_cube(u, self.lower, self.upper))

    def factors(self, theta: ArrayLike) -> dict[str, FloatArray]:
        """Durations, goals, precisions and control costs (as factors) of ``theta``."""
        return pmp_factors(self.check(theta), self.n_phases, self.n_q, self.n_u)

    # -- theta -> cost -> plan -> policy ------------------------------------------------------
    def cost(self, theta: ArrayLike) -> ViaPointCost:
        """The intrinsic cost ``L(tau; theta)`` of eqs. (8.2)-(8.4) with ``g^{[N]}`` = target.

        Raises
        ------
        ShapeError, BoundsError
            Bad ``theta``.
        ConfigError
            Durations that do not fit into the horizon (e.g. ``d^{[1]} >= T dt``).
        """
        return ViaPointCost.from_theta(
            self.check(theta), n_q=self.n_q, n_u=self.n_u, dt=self.dt, horizon=self.horizon,
            final_goal=self.target, running_state_cost=self.running_state_cost,
        )

    def problem(self, cost: ViaPointCost) -> OptimalControlProblem:
        """The optimal-control problem of an intrinsic cost: dynamics, ``x0`` and limits."""
        return OptimalControlProblem(self.dynamics, cost, self.x0,
                                     u_bounds=(self.u_low, self.u_high),
                                     x_bounds=(self.x_low, self.x_high))

    def plan_cost(self, cost: ViaPointCost) -> Plan[AicoInfo]:
        """Plan with AICO for a given intrinsic cost (also one outside the parametrization).

        AICO starts from the direct path through the via-points (ch. 8.2.5) with zero controls.
        """
        if cost.horizon != self.horizon or cost.n_x != self.n_x or cost.n_u != self.n_u:
            raise ConfigError(
                f"the cost is for T = {cost.horizon}, n_x = {cost.n_x}, n_u = {cost.n_u}; the "
                f"PMP plans T = {self.horizon}, n_x = {self.n_x}, n_u = {self.n_u}"
            )
        X_init = straight_line_initialization(self.x0, cost)
        return solve(self.problem(cost), self.options,
                     init=(X_init, np.zeros((self.horizon, self.n_u))))

    def plan(self, theta: ArrayLike) -> Plan[AicoInfo]:
        """AICO's plan for ``theta``: nominal trajectory and the feedback law of eq. (8.5)."""
        return self.plan_cost(self.cost(theta))

    def policy(self, theta: ArrayLike) -> TimeVaryingLinearPolicy:
        """The PMP policy ``u_t = O_t x_t + o_t`` (eq. (8.5)) for ``theta``."""
        return self.plan(theta).policy()

    # -- generalization -----------------------------------------------------------------------
    def with_target(self, target: ArrayLike) -> PlanningMovementPrimitive:
        """The same primitive towards another final via-point ``g^{[N]}`` (re-plan per theta)."""
        return self._copy(target=target)

    def with_start(self, x0: ArrayLike) -> PlanningMovementPrimitive:
        """The same primitive from another initial state."""
        return self._copy(x0=x0)

    def with_dynamics(self, dynamics: Dynamics) -> PlanningMovementPrimitive:
        """The same primitive planning on other dynamics (e.g. an updated learned model)."""
        return self._copy(dynamics=dynamics)

    def _copy(self, **changes: Any) -> PlanningMovementPrimitive:
        args: dict[str, Any] = dict(dynamics=self.dynamics, x0=self.x0, target=self.target)
        args.update(changes)
        return PlanningMovementPrimitive(
            args["dynamics"], args["x0"], args["target"], horizon=self.horizon, dt=self.dt,
            n_phases=self.n_phases, bounds=self.bounds, u_low=self.u_low, u_high=self.u_high,
            x_low=self.x_low, x_high=self.x_high, options=self.options,
            check_bounds=self.check_bounds,
            running_state_cost=self.running_state_cost,
        )


def shift_via_points(
    theta: ArrayLike, offset: ArrayLike, n_phases: int, n_q: int, n_u: int
) -> FloatArray:
    """``theta`` with every free via-point moved by ``offset`` (n_q,): ``g~ = g + offset``.

    The "adapted via-point" variant of Fig. 8.5(c): a via-point at a constant distance from a
    changed target. The result is not bounds-checked (a shifted via-point may leave Table 8.4's
    range; build the primitive with ``check_bounds=False`` to plan it anyway).
    """
    size = pmp_theta_size(n_phases, n_q, n_u)
    th = check_array("theta", theta, (size,)).copy()
    off = check_array("offset", offset, (n_q,))  # a scalar is promoted for n_q = 1; text refused
    block = 1 + 3 * n_q + n_u
    for i in range(n_phases - 1):
        th[i * block + 1 : i * block + 1 + n_q] += off
    return th
