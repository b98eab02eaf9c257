r"""The demo's baselines on the pushed 4-link humanoid: LQR and plain AICO (thesis ch. 8.3.2).

- :func:`lqr_policy`: discrete infinite-horizon LQR (:func:`ocskills.control.dlqr`) on the
  exact linearization of the task's control step at the upright posture ``x_r``,
  ``Q = diag(1e5 I, 10 I)``, ``R = diag(1 / u_max^2)``, run as
  :class:`~ocskills.control.policies.LinearFeedback` clipped to the torque limits.
- :func:`plain_aico_policy`: AICO (Algorithm 2 of the ch. 8 appendix, torque limits
  eq. (8.17), the joint ranges of Table 8.6 as limit costs) with a *plain regulation cost* to
  upright, ``sum_t dt (1e3 |q_t|^2 + 10 |qd_t|^2 + 1e-4 |u_t|^2) + 1e4 |q_T|^2 + 1e3 |qd_T|^2``,
  on the model at the planning step ``plan_dt``; its law ``u = k_i + K_i x`` (eqs. (8.25),
  (8.26)) is held over ``plan_dt / dt`` control steps. This is the PMP's planner without the
  learned via-point: the same options, the cost fixed by hand instead of learned.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ocskills.control import (
    AicoOptions,
    OptimalControlProblem,
    QuadraticCost,
    dlqr,
    linearize,
    solve,
)
from ocskills.control.plan import Plan
from ocskills.control.policies import HeldPolicy, LinearFeedback, ZeroPolicy
from ocskills.core.exceptions import ConfigError
from ocskills.core.protocols import Policy
from ocskills.experiments.ch08_pmp.balance4.policies import N_Q
from ocskills.movement.pmp.failures import PLAN_FAILURES
from ocskills.tasks.balance4 import TABLE_8_6_LOWER, TABLE_8_6_UPPER, Balance4Push

#: LQR weights: angles [1/rad^2], velocities [s^2/rad^2]; controls are weighted by 1/u_max^2.
LQR_ANGLE_WEIGHT, LQR_VELOCITY_WEIGHT = 1e5, 10.0
#: Plain regulation cost of AICO: running angle / velocity / control weights per second and
#: final angle / velocity weights.
REGULATION_WEIGHTS = {"angle": 1e3, "velocity": 10.0, "control": 1e-4,
                      "final_angle": 1e4, "final_velocity": 1e3}


def lqr_policy(task: Balance4Push) -> LinearFeedback:
    """Discrete LQR at ``x_r`` on the task's own control step (module docstring)."""
    x_ref = task.reference_state
    a, b = linearize(task.dynamics, x_ref, np.zeros(task.n_u))
    q = np.diag(np.r_[np.full(N_Q, LQR_ANGLE_WEIGHT), np.full(N_Q, LQR_VELOCITY_WEIGHT)])
    lo, hi = task.control_bounds
    r = np.diag(1.0 / hi**2)
    return LinearFeedback.from_lqr(dlqr(a, b, q, r), x_ref, u_low=lo, u_high=hi)


class PlainAico(NamedTuple):
    """Result of :func:`plain_aico_policy`.

    Attributes
    ----------
    policy : Policy
        The held plan law, or :class:`ZeroPolicy` (no controller) if planning raised.
    plan : Plan or None
        AICO's plan (``None`` if planning raised).
    error : str
        The planner's message when it raised, else ``""``.
    """

    policy: Policy
    plan: Plan | None
    error: str

    @property
    def converged(self) -> bool:
        """Whether AICO met its tolerance."""
        return self.plan is not None and self.plan.converged


def regulation_cost(horizon: int, plan_dt: float) -> QuadraticCost:
    """The plain regulation cost to upright of :func:`plain_aico_policy` (``x_r = 0``)."""
    w = REGULATION_WEIGHTS
    q = np.diag([w["angle"]] * N_Q + [w["velocity"]] * N_Q) * plan_dt
    q_final = np.diag([w["final_angle"]] * N_Q + [w["final_velocity"]] * N_Q)
    return QuadraticCost(q, w["control"] * plan_dt * np.eye(N_Q), horizon, Q_final=q_final)


def hold_ratio(plan_dt: float, dt: float) -> int:
    """``plan_dt / dt`` as a positive integer (control steps per planning step).

    Raises
    ------
    ConfigError
        If ``plan_dt`` [s] is not a positive multiple of ``dt`` [s].
    """
    ratio = plan_dt / dt
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ConfigError(f"plan_dt ({plan_dt} s) must be a multiple of dt ({dt} s)")
    return int(round(ratio))


def plain_aico_policy(task: Balance4Push, plan_dt: float, max_iter: int) -> PlainAico:
    """AICO with the plain regulation cost from the pushed state (module docstring).

    Parameters
    ----------
    task : Balance4Push
        The pushed task (upright target, ``arm_target = 0``).
    plan_dt : float
        Planning step [s], a multiple of ``task.dt``.
    max_iter : int
        AICO sweeps.
    """
    ratio = hold_ratio(plan_dt, task.dt)
    if task.arm_target != 0.0:
        raise ConfigError(f"the regulation cost targets arm = 0 rad, got {task.arm_target}")
    horizon = int(round(task.duration / plan_dt))
    dyn = task.model.discrete(plan_dt, "rk4", 1)
    lo, hi = task.control_bounds
    x0 = task.initial_state(np.random.default_rng(0))  # the scalar push is deterministic
    problem = OptimalControlProblem(
        dyn, regulation_cost(horizon, plan_dt), x0, u_bounds=(lo, hi),
        x_bounds=(np.r_[TABLE_8_6_LOWER, np.full(N_Q, -np.inf)],
                  np.r_[TABLE_8_6_UPPER, np.full(N_Q, np.inf)]),
    )
    options = AicoOptions(max_iter=int(max_iter), tol=1e-4, compute_beliefs=False,
                          guard="on_failure")
    try:
        with np.errstate(all="ignore"):
            plan = solve(problem, options)
    except PLAN_FAILURES as exc:  # a failed plan is the finding: no controller is executed
        return PlainAico(ZeroPolicy(task.n_u), None, str(exc))
    return PlainAico(HeldPolicy(plan.policy(), ratio), plan, "")
