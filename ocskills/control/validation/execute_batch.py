r"""Batched validation of a time-varying linear feedback law over many noise seeds.

For a plan's law ``u_t = clip(k_t + K_t x_t)`` (:class:`~ocskills.control.plan.Plan`,
:class:`~ocskills.control.plan.TimeVaryingLinearPolicy`) the ``B`` noisy executions of
:func:`~ocskills.control.validation.execute.execute` can run side by side: one batched model step
``X_{t+1} = f(X_t, U_t)`` (B, n_x) per control step, and one batched MuJoCo step
(:func:`~ocskills.sim.stepping.batch_step` over the ``B`` states), both in the one loop
:func:`~ocskills.core.rollout.simulate`. The noise of seed ``s`` is the one
:func:`execute` draws for ``seed=s`` (``make_rng(s).standard_normal((T, n_u)) * sigma``), so
each row equals the corresponding single execution. Policies of any other kind are executed one
seed after the other with :func:`execute`.

Each MuJoCo control step restarts from ``(q, qd)`` as a twin does after ``set_state``; for
robots without active constraints (no joint-limit or contact forces) this is the same map as
stepping one twin, otherwise the constraint solver's warm start differs and the runs agree to
its tolerance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import TrajectoryCost
from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.tracking.gains import control_bounds
from ocskills.control.validation.execute import bound_violation, execute
from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Dynamics, Policy
from ocskills.core.rollout import simulate
from ocskills.core.seeding import make_rng
from ocskills.core.shapes import FloatArray, check_array
from ocskills.sim.stepping import batch_step, control_substeps


@dataclass(frozen=True)
class BatchExecutionReport:
    """Result of :func:`execute_batch`: ``B`` executions, one per seed.

    Attributes
    ----------
    seeds : tuple of int
        The noise seeds.
    model_states : ndarray, shape (B, T + 1, n_x)
    model_controls : ndarray, shape (B, T, n_u)
        Applied controls on the model.
    commanded : ndarray, shape (B, T, n_u)
        ``pi(x_t, t) + eps_t`` on the model.
    noise : ndarray, shape (B, T, n_u)
    model_costs : ndarray, shape (B,)
    mujoco_states, mujoco_controls, mujoco_costs : ndarray or None
        The same in MuJoCo (controls after MuJoCo's ctrlrange clamp).
    predicted_cost : float or None
    commanded_violation, applied_violation : float
        Largest torque-limit violation over every run [Nm].
    max_state_difference : float or None
        ``max |x^model - x^mujoco|`` over every run and step.
    """

    seeds: tuple[int, ...]
    model_states: FloatArray
    model_controls: FloatArray
    commanded: FloatArray
    noise: FloatArray
    model_costs: FloatArray
    mujoco_states: FloatArray | None
    mujoco_controls: FloatArray | None
    mujoco_costs: FloatArray | None
    predicted_cost: float | None
    commanded_violation: float
    applied_violation: float
    max_state_difference: float | None

    @property
    def max_cost_gap(self) -> float | None:
        """``max_b |J_mujoco - J_model| / max(|J_model|, 1e-12)`` (relative)."""
        if self.mujoco_costs is None:
            return None
        scale = np.maximum(np.abs(self.model_costs), 1e-12)
        return float(np.max(np.abs(self.mujoco_costs - self.model_costs) / scale))


def _seeds(seeds: Sequence[int]) -> tuple[int, ...]:
    out = tuple(seeds)
    if not out or any(isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0
                      for s in out):
        raise ConfigError(f"seeds must be a non-empty sequence of non-negative ints, got {seeds!r}")
    return tuple(int(s) for s in out)


def _looped(
    policy: Policy, dynamics: Dynamics, cost: TrajectoryCost, x0: ArrayLike | None,
    seeds: tuple[int, ...], twin: Any, kwargs: dict[str, Any],
) -> BatchExecutionReport:
    reps = [execute(policy, dynamics, cost, x0, twin=twin, seed=s, **kwargs) for s in seeds]
    has_mj = reps[0].mujoco is not None

    def stack(get: Any) -> FloatArray:
        return np.stack([get(r) for r in reps])

    return BatchExecutionReport(
        seeds=seeds,
        model_states=stack(lambda r: r.model.states),
        model_controls=stack(lambda r: r.model.controls),
        commanded=stack(lambda r: r.model.info["commanded"]),
        noise=stack(lambda r: r.model.info["noise"]),
        model_costs=stack(lambda r: r.model_cost),
        mujoco_states=stack(lambda r: r.mujoco.states) if has_mj else None,
        mujoco_controls=stack(lambda r: r.mujoco.controls) if has_mj else None,
        mujoco_costs=stack(lambda r: r.mujoco_cost) if has_mj else None,
        predicted_cost=reps[0].predicted_cost,
        commanded_violation=max(r.commanded_violation for r in reps),
        applied_violation=max(r.applied_violation for r in reps),
        max_state_difference=max(r.max_state_difference or 0.0 for r in reps) if has_mj
        else None,
    )


def _costs(cost: TrajectoryCost, X: FloatArray, U: FloatArray) -> FloatArray:
    return np.array([cost.total(X[b], U[b]) for b in range(X.shape[0])])


def execute_batch(
    policy: Policy | Plan,
    dynamics: Dynamics,
    cost: TrajectoryCost,
    x0: ArrayLike | None = None,
    *,
    seeds: Sequence[int],
    twin: Any = None,
    u_low: ArrayLike | None = None,
    u_high: ArrayLike | None = None,
    noise_std: ArrayLike = 0.0,
    predicted_cost: float | None = None,
    clip: bool = True,
) -> BatchExecutionReport:
    """Execute ``policy`` once per noise seed on the model and (optionally) in MuJoCo.

    Arguments as in :func:`~ocskills.control.validation.execute.execute`, with ``seeds`` (B ints)
    instead
    of ``seed``. A :class:`Plan` or :class:`TimeVaryingLinearPolicy` runs batched (a
    ``MujocoTwin`` is then required for the MuJoCo runs); any other policy runs seed by seed.

    Returns
    -------
    BatchExecutionReport

    Raises
    ------
    ConfigError, ShapeError, BoundsError, DivergenceError
        As :func:`execute`; ``ConfigError`` also for bad ``seeds``.
    """
    seed_list = _seeds(seeds)
    if isinstance(policy, Plan):
        if policy.horizon != cost.horizon:
            raise ConfigError(
                f"the plan has {policy.horizon} steps but the cost's horizon is {cost.horizon}"
            )
        x0 = policy.x[0] if x0 is None else x0
        u_low = policy.u_low if u_low is None else u_low
        u_high = policy.u_high if u_high is None else u_high
        predicted_cost = policy.cost if predicted_cost is None else predicted_cost
        policy = policy.policy()
    kwargs = {"u_low": u_low, "u_high": u_high, "noise_std": noise_std,
              "predicted_cost": predicted_cost, "clip": clip}
    batchable_twin = twin is None or hasattr(twin, "batch_rollout")
    if not isinstance(policy, TimeVaryingLinearPolicy) or not batchable_twin:
        return _looped(policy, dynamics, cost, x0, seed_list, twin, kwargs)

    n_x, n_u, T = int(dynamics.n_x), int(dynamics.n_u), int(cost.horizon)
    if x0 is None:
        raise ConfigError("x0 is required unless a Plan is executed")
    x_init = check_array("x0", x0, (n_x,))
    if policy.K.shape[1:] != (n_u, n_x):
        raise ConfigError(
            f"policy gains have shape {policy.K.shape[1:]}, the dynamics need ({n_u}, {n_x})"
        )
    lo, hi = control_bounds(u_low, u_high, n_u)
    std = np.asarray(noise_std, dtype=np.float64)
    std = np.full(n_u, float(std)) if std.ndim == 0 else check_array("noise_std", std, (n_u,))
    if np.any(std < 0):
        raise ConfigError(f"noise_std must be >= 0, got {std}")
    noisy = bool(np.any(std > 0))
    eps = np.stack([make_rng(s).standard_normal((T, n_u)) * std if noisy else np.zeros((T, n_u))
                    for s in seed_list])
    bounds = (lo, hi) if clip else None
    substeps = 1 if twin is None else control_substeps(float(dynamics.dt), float(twin.dt))
    model = simulate(dynamics, policy, x_init, eps, bounds, label="batched execution")
    Xm, Um, Cm = model.states, model.controls, model.actions + eps
    commanded_viol = bound_violation(Cm, lo, hi)
    applied_viol = bound_violation(Um, lo, hi)
    Xj = Uj = Jj = None
    diff = None
    if twin is not None:
        mj = simulate(batch_step(twin, substeps), policy, x_init, eps, bounds, n_u=n_u,
                      label="batched execution in MuJoCo")
        Xj, Cj = mj.states, mj.actions + eps
        c_lo, c_hi = twin.ctrl_range
        Uj = np.clip(mj.controls, c_lo, c_hi)  # the torques MuJoCo applies
        Jj = _costs(cost, Xj, Uj)
        diff = float(np.max(np.abs(Xj - Xm)))
        commanded_viol = max(commanded_viol, bound_violation(Cj, lo, hi))
        applied_viol = max(applied_viol, bound_violation(Uj, lo, hi))
    return BatchExecutionReport(
        seeds=seed_list, model_states=Xm, model_controls=Um, commanded=Cm, noise=eps,
        model_costs=_costs(cost, Xm, Um), mujoco_states=Xj, mujoco_controls=Uj, mujoco_costs=Jj,
        predicted_cost=None if predicted_cost is None else float(predicted_cost),
        commanded_violation=commanded_viol, applied_violation=applied_viol,
        max_state_difference=diff,
    )
