r"""The one roll-out loop of ocskills.

:func:`simulate` runs a policy in closed loop with a step function,

.. math:: a_t = \pi(x_t, t), \qquad u_t = \operatorname{clip}(a_t + \varepsilon_t,
          u_{min}, u_{max}), \qquad x_{t+1} = f(x_t, u_t, t), \qquad t = 0, \dots, T - 1,

where the policy is a :class:`~ocskills.core.protocols.Policy` (``act(x, t)``), a time-varying
affine law (:class:`~ocskills.core.protocols.AffinePolicy`) or an open-loop control sequence,
``eps_t`` are control-noise draws made by the caller, and the step ``f`` is a
:class:`~ocskills.core.protocols.Dynamics` or any function ``f(x, u, t)`` (a task's environment
step, a MuJoCo twin, a linear time-varying system). A single roll-out (``x0`` shape (n_x,)) can
stop at a terminal state and accumulate step costs; a batch of ``B`` roll-outs (``x0`` shape
(B, n_x), or noise / controls with a leading batch axis) advances all of them with one batched
step per time step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, DivergenceError, ShapeError
from ocskills.core.protocols import AffinePolicy, Dynamics, Policy, Simulator
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: ``f(x, u, t) -> x_next``: one control step from state(s) ``x`` with control(s) ``u``.
StepFunction = Callable[[FloatArray, FloatArray, int], FloatArray]
#: ``c(x_t, u_t, x_{t+1}, t) -> float``: cost of one transition (single roll-outs).
StageCostHook = Callable[[FloatArray, FloatArray, FloatArray, int], float]
#: ``done(x) -> bool``: whether a state ends the roll-out (single roll-outs).
Termination = Callable[[FloatArray], bool]
#: What :func:`simulate` accepts as a policy.
PolicyLike = Policy | AffinePolicy | FloatArray


@dataclass(frozen=True)
class Simulation:
    """Result of :func:`simulate`.

    Attributes
    ----------
    states : ndarray, shape (T + 1, n_x) or (B, T + 1, n_x)
        ``x_0 .. x_T`` (``T``: the executed steps).
    controls : ndarray, shape (T, n_u) or (B, T, n_u)
        Applied controls ``u_t`` (after noise and clipping).
    actions : ndarray, shape (T, n_u) or (B, T, n_u)
        The policy's outputs (or the open-loop controls) ``a_t``, before noise and clipping.
    step_costs : ndarray, shape (T,) or (B, T)
        Values of the stage-cost hook (zeros without a hook).
    terminated : bool
        Whether the roll-out stopped at a terminal state.
    """

    states: FloatArray
    controls: FloatArray
    actions: FloatArray
    step_costs: FloatArray
    terminated: bool

    @property
    def n_steps(self) -> int:
        """Number of executed steps ``T``."""
        return int(self.controls.shape[-2])


def simulator_step(simulator: Simulator, x0: FloatArray) -> StepFunction:
    """Reset ``simulator`` to ``x0`` and return its step ``f(x, u, t) = simulator.step(u)``.

    The simulator holds the state itself: the returned step ignores ``x`` and must be driven
    from ``x0`` step by step (single roll-outs).
    """
    simulator.reset(x0)

    def step(x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        return simulator.step(u)

    return step


def _step_function(step: StepFunction | Dynamics, dynamics: Dynamics | None) -> StepFunction:
    if dynamics is not None:
        def model_step(x: FloatArray, u: FloatArray, t: int) -> FloatArray:
            return dynamics.step(x, u)

        return model_step
    if not callable(step):
        raise ConfigError(
            f"step must be a Dynamics or a function f(x, u, t), got {type(step).__name__}"
        )
    return step


def _box(bounds: tuple[ArrayLike, ArrayLike] | None,
         n_u: int) -> tuple[FloatArray, FloatArray] | None:
    """The bounds as arrays (n_u,), or ``None`` when they clip nothing (all infinite)."""
    if bounds is None:
        return None
    lo = np.asarray(bounds[0], dtype=np.float64)
    hi = np.asarray(bounds[1], dtype=np.float64)
    if lo.shape != (n_u,) or hi.shape != (n_u,):
        lo, hi = np.broadcast_to(lo, (n_u,)), np.broadcast_to(hi, (n_u,))
    if (lo == -np.inf).all() and (hi == np.inf).all():
        return None
    return lo, hi


def _n_u(dynamics: Dynamics | None, law: AffinePolicy | None, controls: FloatArray | None,
         noise: FloatArray | None, bounds: tuple[ArrayLike, ArrayLike] | None,
         n_u: int | None) -> int:
    if n_u is not None:
        return int(n_u)
    if dynamics is not None:
        return int(dynamics.n_u)
    if noise is not None:
        return int(noise.shape[-1])
    if controls is not None:
        return int(controls.shape[-1])
    if law is not None:
        return int(law.k.shape[-1])
    if bounds is not None:
        return int(np.size(bounds[0]))
    raise ConfigError("simulate cannot tell the control dimension: pass n_u")


def simulate(
    step: StepFunction | Dynamics,
    policy: PolicyLike,
    x0: FloatArray,
    noise: FloatArray | None = None,
    bounds: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    n_steps: int | None = None,
    n_u: int | None = None,
    terminated: Termination | None = None,
    stage_cost: StageCostHook | None = None,
    check_finite: bool = True,
    label: str = "simulation",
) -> Simulation:
    """Roll out ``policy`` through ``step`` from ``x0`` (module docstring).

    Parameters
    ----------
    step : Dynamics or callable
        ``dynamics.step(x, u)`` or ``f(x, u, t) -> x_next``; batched roll-outs call it with
        ``x`` (B, n_x) and ``u`` (B, n_u) and expect (B, n_x).
    policy : Policy, AffinePolicy or array_like
        ``act(x, t)`` (single roll-outs; it gets a copy of ``x``), a time-varying affine law
        (evaluated as ``clip(k_t + X K_t^T)`` on a batch), or open-loop controls (T, n_u) or
        (B, T, n_u).
    x0 : array_like, shape (n_x,) or (B, n_x)
        Initial state(s); one state is shared by every roll-out of a batch.
    noise : array_like, shape (T, n_u) or (B, T, n_u), optional
        Control noise ``eps_t`` added to the actions (``None``: nothing is added).
    bounds : (lower, upper), each float or array_like (n_u,), optional
        Box the noisy controls are clipped to (``None``: no clipping).
    n_steps : int, optional
        Number of steps ``T`` (default: the length of the open-loop controls or of the noise,
        else the affine law's horizon).
    n_u : int, optional
        Control dimension, where neither the dynamics, the noise, the controls, the law nor the
        bounds tell it.
    terminated : callable, optional
        ``done(x)``; a single roll-out stops at the first state (``x_0`` included) where it
        holds.
    stage_cost : callable, optional
        ``c(x_t, u_t, x_{t+1}, t)`` accumulated into ``step_costs`` (single roll-outs).
    check_finite : bool
        Raise :class:`DivergenceError` at the first non-finite state.
    label : str
        Name of the roll-out in error messages.

    Returns
    -------
    Simulation

    Raises
    ------
    ConfigError
        A step that is not callable, a bad ``n_steps``, options a batch does not support.
    ShapeError, NonFiniteError
        Inputs or policy outputs of the wrong shape or non-finite.
    DivergenceError
        The step raised it or produced a non-finite state; the message names ``label`` and
        the step.
    """
    # hasattr first: a runtime protocol check is slow, and most steps are plain functions
    dynamics = step if hasattr(step, "jacobians") and isinstance(step, Dynamics) else None
    f = _step_function(step, dynamics)
    x = check_array("x0", x0)
    eps = None if noise is None else check_array("noise", noise)
    controls = (check_array("controls", policy) if isinstance(policy, np.ndarray | list)
                else None)
    law = (policy if controls is None and hasattr(policy, "K") and isinstance(policy, AffinePolicy)
           else None)
    batched = x.ndim == 2 or (eps is not None and eps.ndim == 3) or (
        controls is not None and controls.ndim == 3)
    nu = _n_u(dynamics, law, controls, eps, bounds, n_u)
    if n_steps is None:
        if controls is not None:
            n_steps = int(controls.shape[-2])
        elif eps is not None:
            n_steps = int(eps.shape[-2])
        elif law is not None:
            n_steps = int(law.K.shape[0])
        else:
            raise ConfigError(f"{label}: pass n_steps (the policy does not fix a horizon)")
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 0:
        raise ConfigError(f"n_steps must be a non-negative integer, got {n_steps!r}")
    box = _box(bounds, nu)
    if batched:
        if terminated is not None or stage_cost is not None:
            raise ConfigError("batched roll-outs take no termination test or stage-cost hook")
        return _simulate_batch(f, policy, law, controls, x, eps, box, int(n_steps), nu,
                               check_finite, label)
    return _simulate_single(f, policy, controls, x, eps, box, int(n_steps), nu, terminated,
                            stage_cost, check_finite, label)


def _checked_step(f: StepFunction, x: FloatArray, u: FloatArray, t: int, check_finite: bool,
                  label: str) -> FloatArray:
    try:
        x_next = f(x, u, t)
    except DivergenceError as exc:
        raise DivergenceError(f"{label} diverged at step {t}: {exc}") from exc
    x_next = np.asarray(x_next, dtype=np.float64)
    if check_finite and not np.all(np.isfinite(x_next)):
        raise DivergenceError(f"{label} produced a non-finite state at step {t}")
    return x_next


def _simulate_single(
    f: StepFunction, policy: PolicyLike, controls: FloatArray | None, x: FloatArray,
    eps: FloatArray | None, box: tuple[FloatArray, FloatArray] | None, n_steps: int, nu: int,
    terminated: Termination | None, stage_cost: StageCostHook | None, check_finite: bool,
    label: str,
) -> Simulation:
    if controls is not None:
        actions = check_array("controls", controls, (n_steps, nu))
        act = None
    elif isinstance(policy, Policy):
        actions = np.zeros((n_steps, nu))
        act = policy
    else:
        raise ConfigError(f"policy must have act(x, t), got {type(policy).__name__}")
    if eps is not None:
        eps = check_array("noise", eps, (n_steps, nu))
    states, applied, costs = [x], [], []
    done = bool(terminated(x)) if terminated is not None else False
    t = 0
    while t < n_steps and not done:
        if act is not None:
            actions[t] = check_array(f"policy output at step {t}", act.act(x.copy(), t), (nu,))
        u = actions[t] + eps[t] if eps is not None else actions[t].copy()
        if box is not None:
            u = np.clip(u, box[0], box[1])
        x_next = _checked_step(f, x, u, t, check_finite, label)
        if stage_cost is not None:
            costs.append(stage_cost(x, u, x_next, t))
        applied.append(u)
        states.append(x_next)
        x = x_next
        done = bool(terminated(x)) if terminated is not None else False
        t += 1
    return Simulation(
        states=np.array(states),
        controls=np.array(applied).reshape(t, nu),
        actions=actions[:t].copy(),
        step_costs=np.array(costs, dtype=np.float64) if stage_cost is not None else np.zeros(t),
        terminated=done,
    )


def _simulate_batch(
    f: StepFunction, policy: PolicyLike, law: AffinePolicy | None, controls: FloatArray | None,
    x0: FloatArray, eps: FloatArray | None, box: tuple[FloatArray, FloatArray] | None,
    n_steps: int, nu: int, check_finite: bool, label: str,
) -> Simulation:
    sizes = {a.shape[0] for a, nd in ((x0, 2), (eps, 3), (controls, 3))
             if a is not None and a.ndim == nd}
    if len(sizes) > 1:
        raise ShapeError("batch (x0, noise, controls)", (max(sizes),), (min(sizes),))
    B = sizes.pop()
    n_x = x0.shape[-1]
    if eps is not None:
        eps = check_array("noise", eps, (*eps.shape[:-2], n_steps, nu))
        if eps.ndim == 2:
            eps = np.broadcast_to(eps, (B, n_steps, nu))
    open_loop = np.empty((B, 0, nu))  # replaced by the open-loop controls, if given
    if controls is not None:
        open_loop = np.broadcast_to(
            check_array("controls", controls, (*controls.shape[:-2], n_steps, nu)),
            (B, n_steps, nu))
    elif law is None:
        raise ConfigError(
            f"a batched roll-out needs a time-varying affine law or open-loop controls, got "
            f"{type(policy).__name__}"
        )
    elif law.K.ndim != 3 or law.K.shape[1:] != (nu, n_x):
        raise ShapeError("policy gains K", (None, nu, n_x), law.K.shape)
    gains = law.K if law is not None else np.empty((0, nu, n_x))
    terms = law.k if law is not None else np.empty((0, nu))
    last = gains.shape[0] - 1
    law_box = None if law is None else _box((law.u_low, law.u_high), nu)
    X = np.empty((B, n_steps + 1, n_x))
    U = np.empty((B, n_steps, nu))
    actions = np.empty((B, n_steps, nu))
    X[:, 0] = x0
    for t in range(n_steps):
        if law is not None:
            i = t if t < last else last
            a = terms[i] + X[:, t] @ gains[i].T
            if law_box is not None:
                a = np.clip(a, law_box[0], law_box[1])
        else:
            a = open_loop[:, t]
        actions[:, t] = a
        u = a + eps[:, t] if eps is not None else a
        U[:, t] = np.clip(u, box[0], box[1]) if box is not None else u
        X[:, t + 1] = _checked_step(f, X[:, t], U[:, t], t, check_finite, label).reshape(B, n_x)
    return Simulation(states=X, controls=U, actions=actions, step_costs=np.zeros((B, n_steps)),
                      terminated=False)
