r"""The hand-set ("optimal") PMP of the via-point task (ch. 8.3.1), derived from its cost.

The extrinsic cost of the task (:mod:`ocskills.tasks.viapoint`, ``dt = 10 ms``, ``T = 50``
steps, via-point step ``v = t_v / dt = 30``)

.. math:: C(\tau) = 10^4 \dot\phi_T^2 + 10^5 (g_T - \phi_T)^2 + 10^5 (g_v - \phi_v)^2
          + 5\,dt\,10^{-1} \sum_{t=0}^{T-1} u_t^2

is quadratic, and the system is linear: the thesis reads the PMP parameters off it. The
via-point cost of eq. (8.3) charges ``(x_t - g^{[i]})^T R^{[i]} (x_t - g^{[i]})`` at *every*
step of phase ``i`` and ``R^{[i]} / dt`` at its last step. Matching the via-point and final
terms therefore needs ``R^{[i]} = dt x (extrinsic weight)``:

- via-point (end of phase 1, ``d^{[1]} = t_v``, ``g^{[1]} = g_v``): ``R^{[1]}_{phi} / dt =
  10^5`` gives ``R^{[1]}_{phi} = 10^5 dt = 10^3``; velocity precision ``~0`` (the velocity is
  free at the via-point);
- final via-point: ``R^{[2]} / dt = diag(10^5, 10^4)``, i.e. ``R^{[2]} = dt diag(10^5, 10^4)
  = diag(10^3, 10^2)``;
- control costs ``H^{[i]} = 5 dt 10^{-1} = 5 10^{-3}`` in both phases (no ``1/dt``).

:func:`viapoint_handset_theta` returns these parameters in the thesis' ``N = 2``
parametrization (eq. (8.4), the searched space of Table 8.4). Its intrinsic cost is **not**
the extrinsic cost: it also charges ``10^3 (\phi_t - g_v)^2`` at the 30 steps ``t = 0..29``
before the via-point and ``diag(10^3, 10^2)`` on the deviation from the target at the 19 steps
``t = 31..49`` - eq. (8.3) has no way to switch the state cost off inside a phase (its
precisions are ``exp r > 0`` and constant per phase). The LQG optimum of the task is still a
via-point cost of the form (8.3), with four phases (:func:`viapoint_lqg_cost`):

=====  =================  ====================  =========================
phase  steps              ``R^{[i]}``           ``g^{[i]}``
=====  =================  ====================  =========================
1      ``0 .. v-1``       ``0``                 (unused)
2      ``v`` (one step)   ``dt diag(10^5, 0)``  ``[g_v, 0]``
3      ``v+1 .. T-1``     ``0``                 (unused)
4      ``T`` (one step)   ``dt diag(10^5, 10^4)`` ``[g_T, 0]``
=====  =================  ====================  =========================

with ``H^{[i]} = 5 dt 10^{-1}`` everywhere. Its per-step weights are exactly those of ``C``,
so ``L(tau) = C(tau)`` for every trajectory (tested), and AICO on it returns the optimal LQG
controller of the task (one sweep on a linear system with ``Q -> 0``; certainty equivalence
makes it optimal under the control noise as well). Zero precisions have no log, so this cost is
outside the log-space parametrization; it is what "the PMP solution is the optimal solution"
of ch. 8.3.1 means exactly.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.movement.pmp.parameters import pmp_theta
from ocskills.movement.pmp.viapoint_cost import ViaPointCost
from ocskills.tasks.viapoint import ViaPointTask

#: Weights of the extrinsic cost of ch. 8.3.1: via-point position, final position, final
#: velocity, and the control weight per unit ``dt`` (``5 dt 1e-1``).
VIA_WEIGHT, FINAL_POSITION_WEIGHT, FINAL_VELOCITY_WEIGHT = 1e5, 1e5, 1e4
CONTROL_WEIGHT_PER_DT = 5e-1
#: "~0" velocity precision at the first via-point: the lower bound of Table 8.4.
HANDSET_VELOCITY_PRECISION = 1e-6


def _task_constants(task: ViaPointTask) -> tuple[float, int, int, float, float]:
    dt, T, v = float(task.dt), int(task.horizon), int(task.via_index)
    return dt, T, v, float(task.via_point), float(task.target)


def viapoint_control_cost(dt: float) -> float:
    """``H = 5 dt 1e-1`` [cost / (m/s^2)^2] per step."""
    return CONTROL_WEIGHT_PER_DT * dt


def viapoint_handset_theta(
    task: ViaPointTask, velocity_precision: float = HANDSET_VELOCITY_PRECISION
) -> FloatArray:
    """The hand-set ``N = 2`` PMP parameters of the via-point task (module docstring).

    ``theta = [d1, g1, log R1_phi, log R1_phid, log H1, log R2_phi, log R2_phid, log H2]`` with
    ``d1 = t_v``, ``g1 = g_v``, ``R1 = dt diag(1e5, velocity_precision / dt)`` (so the
    via-point step carries ``1e5`` on the position and ``velocity_precision / dt`` on the
    velocity), ``R2 = dt diag(1e5, 1e4)``, ``H1 = H2 = 5 dt 1e-1``.
    """
    dt, _, v, g_v, _ = _task_constants(task)
    if not (np.isfinite(velocity_precision) and velocity_precision > 0):
        raise ConfigError(f"velocity_precision must be > 0, got {velocity_precision!r}")
    h = viapoint_control_cost(dt)
    return pmp_theta(
        durations=[v * dt],
        goals=[[g_v]],
        precisions=[[VIA_WEIGHT * dt, velocity_precision],
                    [FINAL_POSITION_WEIGHT * dt, FINAL_VELOCITY_WEIGHT * dt]],
        control_costs=[[h], [h]],
    )


def viapoint_lqg_cost(task: ViaPointTask) -> ViaPointCost:
    """The four-phase via-point cost equal to the task's extrinsic cost (module docstring).

    Raises
    ------
    ConfigError
        If the via-point step ``v`` does not satisfy ``2 <= v <= T - 2`` (then some of the
        four phases would be empty).
    """
    dt, T, v, g_v, g_T = _task_constants(task)
    if not 2 <= v <= T - 2:
        raise ConfigError(f"the exact via-point encoding needs 2 <= via step <= T - 2, got "
                          f"via step {v} with T = {T}")
    h = viapoint_control_cost(dt)
    return ViaPointCost(
        goals=[[0.0], [g_v], [g_T], [g_T]],
        precisions=[[0.0, 0.0], [VIA_WEIGHT * dt, 0.0], [0.0, 0.0],
                    [FINAL_POSITION_WEIGHT * dt, FINAL_VELOCITY_WEIGHT * dt]],
        control_costs=[[h]] * 4,
        durations=[(v - 1) * dt, dt, (T - 1 - v) * dt, dt],
        dt=dt,
        horizon=T,
    )
