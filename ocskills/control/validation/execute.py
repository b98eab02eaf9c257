r"""Planner-level validation: execute a policy on the model and in MuJoCo and compare costs.

:func:`execute` runs any policy (a :class:`~ocskills.control.plan.Plan`'s feedback law, a
tracking controller, anything with ``act(x, t)``) from ``x0`` for ``T`` steps

.. math:: u_t = \operatorname{clip}(\pi(x_t, t) + \varepsilon_t, u_{min}, u_{max}),\qquad
          \varepsilon_t \sim \mathcal N(0, \operatorname{diag}(\sigma^2))

on (a) the symbolic model (any :class:`~ocskills.core.protocols.Dynamics`) and (b) the MuJoCo
twin, with the same noise draws on both (one seeded generator), and reports the cost the planner
predicted, the cost on the model and the cost measured in MuJoCo (all with the same
:class:`~ocskills.control.costs.trajectory_cost.TrajectoryCost`), the torque-limit violations of the
commanded (``pi + eps``) and applied controls, and the largest state difference model vs
MuJoCo. Both runs are roll-outs of the one loop :func:`~ocskills.core.rollout.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import TrajectoryCost
from ocskills.control.plan import Plan
from ocskills.control.tracking.gains import control_bounds
from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Dynamics, Policy, Simulator
from ocskills.core.records import Trajectory
from ocskills.core.rollout import Simulation, simulate, simulator_step
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import FloatArray, check_array
from ocskills.sim.stepping import TwinStepper, control_substeps

if TYPE_CHECKING:
    from ocskills.sim.twin import MujocoTwin


@dataclass(frozen=True)
class ExecutionReport:
    """Result of :func:`execute`.

    Attributes
    ----------
    model : Trajectory
        Run on the symbolic model; ``step_costs`` are the cost's stage values and
        ``info["final_cost"]`` its final value, ``info["commanded"]`` the commanded controls
        ``pi(x_t, t) + eps_t`` (T, n_u), ``info["noise"]`` the noise ``eps_t``.
    mujoco : Trajectory or None
        The same in MuJoCo (``controls``: the torques MuJoCo applied after its ctrlrange clamp).
    predicted_cost : float or None
        The planner's cost (``plan.cost``), if known.
    model_cost : float
        ``J(X, U)`` of the model run.
    mujoco_cost : float or None
        ``J(X, U)`` of the MuJoCo run.
    commanded_violation : float
        ``max_t,i max(u_min - u, u - u_max, 0)`` of the commanded controls over both runs [Nm].
    applied_violation : float
        The same for the applied controls (0 whenever ``clip`` is set).
    max_state_difference : float or None
        ``max_t ||x_t^model - x_t^mujoco||_inf``.
    u_low, u_high : ndarray, shape (n_u,)
        The control bounds the violations refer to.
    """

    model: Trajectory
    mujoco: Trajectory | None
    predicted_cost: float | None
    model_cost: float
    mujoco_cost: float | None
    commanded_violation: float
    applied_violation: float
    max_state_difference: float | None
    u_low: FloatArray
    u_high: FloatArray

    @property
    def cost_gap(self) -> float | None:
        """``|J_mujoco - J_model| / max(|J_model|, 1e-12)`` (relative)."""
        if self.mujoco_cost is None:
            return None
        return abs(self.mujoco_cost - self.model_cost) / max(abs(self.model_cost), 1e-12)

    @property
    def prediction_gap(self) -> float | None:
        """``|J_model - J_predicted| / max(|J_predicted|, 1e-12)`` (relative)."""
        if self.predicted_cost is None:
            return None
        return abs(self.model_cost - self.predicted_cost) / max(abs(self.predicted_cost), 1e-12)


def bound_violation(u: ArrayLike, u_low: FloatArray, u_high: FloatArray) -> float:
    """``max(u_low - u, u - u_high, 0)`` over all entries of ``u`` (..., n_u) [Nm]."""
    ua = np.asarray(u, dtype=np.float64)
    if ua.size == 0:
        return 0.0
    return float(max(np.max(u_low - ua), np.max(ua - u_high), 0.0))


def _simulator(twin: Any, dt: float) -> tuple[Simulator, Any]:
    """The simulator to drive and the MuJoCo twin inside it (or ``None``)."""
    if hasattr(twin, "set_state") and hasattr(twin, "get_state") and hasattr(twin, "step"):
        return TwinStepper(twin, control_substeps(dt, float(twin.dt))), twin
    if hasattr(twin, "reset") and hasattr(twin, "step"):
        return twin, getattr(twin, "twin", None)
    raise ConfigError(
        f"twin must be a MujocoTwin or a simulator with reset(x) and step(u), got "
        f"{type(twin).__name__}"
    )


def _trajectory(run: Simulation, noise: FloatArray, cost: TrajectoryCost, dt: float,
                backend: str, controls: FloatArray) -> Trajectory:
    """The run with the cost's stage values as step costs (``controls``: those charged)."""
    values = cost.values(run.states, controls)
    info = {"backend": backend, "commanded": run.actions + noise, "noise": noise.copy(),
            "final_cost": float(values[-1])}
    return Trajectory(states=run.states, controls=controls, dt=dt,
                      step_costs=np.asarray(values[:-1]), info=info)


def _plan_defaults(
    plan: Plan, cost: TrajectoryCost, x0: ArrayLike | None, u_low: ArrayLike | None,
    u_high: ArrayLike | None, predicted_cost: float | None,
) -> tuple[Policy, ArrayLike, ArrayLike | None, ArrayLike | None, float | None]:
    """The plan's policy and its defaults of ``x0``, the bounds and the predicted cost."""
    if plan.horizon != cost.horizon:
        raise ConfigError(
            f"the plan has {plan.horizon} steps but the cost's horizon is {cost.horizon}"
        )
    return (plan.policy(), plan.x[0] if x0 is None else x0,
            plan.u_low if u_low is None else u_low, plan.u_high if u_high is None else u_high,
            plan.cost if predicted_cost is None else predicted_cost)


def _noise_std(noise_std: ArrayLike, n_u: int) -> FloatArray:
    """``noise_std`` as (n_u,) standard deviations >= 0 (a scalar is broadcast)."""
    std = np.asarray(noise_std, dtype=np.float64)
    std = np.full(n_u, float(std)) if std.ndim == 0 else check_array("noise_std", std, (n_u,))
    if np.any(std < 0):
        raise ConfigError(f"noise_std must be >= 0, got {std}")
    return std


def _mujoco_run(sim: Simulator, mj_twin: Any, policy: Policy, x_init: FloatArray,
                eps: FloatArray, bounds: tuple[FloatArray, FloatArray] | None,
                cost: TrajectoryCost, dt: float) -> tuple[Trajectory, FloatArray]:
    """The run in the simulator and the controls it applied (MuJoCo's ctrlrange clamp)."""
    n_u = eps.shape[1]
    mj = simulate(simulator_step(sim, x_init), policy, x_init, eps, bounds, n_u=n_u,
                  label="execution in MuJoCo")
    mj_u = mj.controls
    if mj_twin is not None:  # the torques MuJoCo really applies (ctrlrange clamp)
        mj_u = np.array([mj_twin.clamp_control(u)[0] for u in mj_u]).reshape(mj_u.shape)
    return _trajectory(mj, eps, cost, dt, "mujoco", mj_u), mj_u


def execute(
    policy: Policy | Plan,
    dynamics: Dynamics,
    cost: TrajectoryCost,
    x0: ArrayLike | None = None,
    *,
    twin: MujocoTwin | Simulator | None = None,
    u_low: ArrayLike | None = None,
    u_high: ArrayLike | None = None,
    noise_std: ArrayLike = 0.0,
    seed: SeedLike = None,
    predicted_cost: float | None = None,
    clip: bool = True,
) -> ExecutionReport:
    """Execute ``policy`` for ``cost.horizon`` steps on the model and (optionally) in MuJoCo.

    Parameters
    ----------
    policy : Policy or Plan
        Anything with ``act(x, t)``; a :class:`Plan` runs ``plan.policy()`` and supplies the
        defaults of ``x0`` (``plan.x[0]``), the bounds and ``predicted_cost`` (``plan.cost``).
    dynamics : Dynamics
        The model, e.g. ``SymbolicModel.discrete(dt, "semi_implicit_euler")``.
    cost : TrajectoryCost
        Cost evaluated on both runs; its horizon is the number of steps ``T``.
    x0 : array_like, shape (n_x,)
        Initial state.
    twin : MujocoTwin or Simulator, optional
        The MuJoCo twin (its time step must divide ``dynamics.dt``), or any simulator with
        ``reset(x)`` / ``step(u)`` (e.g. a task's ``simulator()``).
    u_low, u_high : float or array_like (n_u,), optional
        Control bounds [Nm] (default: the plan's, else unbounded).
    noise_std : float or array_like (n_u,)
        Standard deviation of the additive control noise [Nm].
    seed : int, Generator, SeedSequence or None
        Seed of the noise; both runs use the same draws.
    predicted_cost : float, optional
        The planner's prediction (overrides ``plan.cost``).
    clip : bool
        Clip ``pi + eps`` to the bounds before applying it (``False``: apply it unclipped on
        the model; MuJoCo still clamps to its ``ctrlrange``).

    Returns
    -------
    ExecutionReport

    Raises
    ------
    ConfigError
        Bad noise, a twin time step that does not divide ``dt``, an object that is no twin, a
        plan whose horizon differs from the cost's.
    ShapeError, NonFiniteError
        ``x0`` or policy outputs of the wrong shape or non-finite.
    BoundsError
        Lower bound above upper bound.
    DivergenceError
        A run became non-finite or unstable.
    """
    n_x, n_u = int(dynamics.n_x), int(dynamics.n_u)
    if isinstance(policy, Plan):
        policy, x0, u_low, u_high, predicted_cost = _plan_defaults(
            policy, cost, x0, u_low, u_high, predicted_cost)
    if not isinstance(policy, Policy):
        raise ConfigError(f"policy must have act(x, t), got {type(policy).__name__}")
    if x0 is None:
        raise ConfigError("x0 is required unless a Plan is executed")
    x_init = check_array("x0", x0, (n_x,))
    lo, hi = control_bounds(u_low, u_high, n_u)
    std = _noise_std(noise_std, n_u)
    n_steps = int(cost.horizon)
    sim, mj_twin = (None, None) if twin is None else _simulator(twin, float(dynamics.dt))
    bounds = (lo, hi) if clip else None
    gen = make_rng(seed)  # one set of noise draws for both runs
    eps = (gen.standard_normal((n_steps, n_u)) * std if np.any(std > 0)
           else np.zeros((n_steps, n_u)))
    dt = float(dynamics.dt)

    model = simulate(dynamics, policy, x_init, eps, bounds, label="execution on the model")
    model_run = _trajectory(model, eps, cost, dt, "symbolic", model.controls)
    mj = None if sim is None else _mujoco_run(sim, mj_twin, policy, x_init, eps, bounds, cost, dt)
    return _report(model_run, mj, predicted_cost, lo, hi)


def _report(model_run: Trajectory, mj: tuple[Trajectory, FloatArray] | None,
            predicted_cost: float | None, lo: FloatArray, hi: FloatArray) -> ExecutionReport:
    """The report of the model run and the MuJoCo run with its applied controls, if any."""
    commanded = [model_run.info["commanded"]]
    applied = [model_run.controls]
    mj_run: Trajectory | None = None
    mj_cost: float | None = None
    diff: float | None = None
    if mj is not None:
        mj_run, mj_u = mj
        mj_cost = float(np.sum(mj_run.step_costs) + mj_run.info["final_cost"])
        diff = float(np.max(np.abs(mj_run.states - model_run.states)))
        commanded.append(mj_run.info["commanded"])
        applied.append(mj_u)
    return ExecutionReport(
        model=model_run,
        mujoco=mj_run,
        predicted_cost=None if predicted_cost is None else float(predicted_cost),
        model_cost=float(np.sum(model_run.step_costs) + model_run.info["final_cost"]),
        mujoco_cost=mj_cost,
        commanded_violation=max(bound_violation(c, lo, hi) for c in commanded),
        applied_violation=max(bound_violation(a, lo, hi) for a in applied),
        max_state_difference=diff,
        u_low=lo,
        u_high=hi,
    )
