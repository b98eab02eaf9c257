r"""Goal nodes ``x^G`` of the 3-link arm: configurations with the tip at the goal (ch3-arm3).

The task's goal is a disc for the tip; the graph learner needs one goal state ``x^G`` in joint
space, and its exploration score charges every candidate the direct local controller's time to
it (Sec. 3.3.1). The collision-free configurations with the tip at the goal center form a
one-parameter family, parametrized by the absolute angle ``phi_3`` of link 3: the second elbow
lies at ``p_2 = g - l_3 (-sin phi_3, cos phi_3)`` and the first two links reach it in two
branches (law of cosines),

.. math:: \phi_1 = \operatorname{atan2}(-p_{2,x}, p_{2,z})
          \pm \arccos\frac{l_1^2 + |p_2|^2 - l_2^2}{2 l_1 |p_2|},

``q = (phi_1, phi_2 - phi_1, phi_3 - phi_2)`` with ``phi_2`` the direction from the first elbow
to ``p_2`` (angles from the vertical, positive towards -x, as in :mod:`ocskills.tasks.arm3_reach`).
:func:`nearest_goal_configuration` picks the member that the straight-line controller reaches
soonest from the start, ``min_q max_i |q_i - q^S_i| / v_max``.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray
from ocskills.robots.catalog import robot_spec
from ocskills.tasks.arm3_reach import Arm3Reach


def goal_family(task: Arm3Reach, n_angles: int = 1440) -> FloatArray:
    """Collision-free configurations (m, 3) [rad] in the joint box with the tip at the goal.

    ``phi_3`` on ``n_angles`` equally spaced values of [-pi, pi), both elbow branches (module
    docstring); tip error below 1e-9 m by forward kinematics.

    Raises
    ------
    ConfigError
        For ``n_angles`` < 8.
    """
    if n_angles < 8:
        raise ConfigError(f"n_angles must be at least 8, got {n_angles}")
    l1, l2, l3 = (link.length for link in robot_spec("arm3").links)
    goal = np.asarray(task.goal, dtype=np.float64)
    phi3 = np.linspace(-np.pi, np.pi, n_angles, endpoint=False)
    p2 = goal[None] - l3 * np.stack([-np.sin(phi3), np.cos(phi3)], axis=1)
    r = np.linalg.norm(p2, axis=1)
    cos_a = (l1**2 + r**2 - l2**2) / (2 * l1 * np.maximum(r, 1e-12))
    ok = np.abs(cos_a) <= 1.0
    p2, phi3, cos_a = p2[ok], phi3[ok], cos_a[ok]
    out = []
    for sign in (1.0, -1.0):
        phi1 = np.arctan2(-p2[:, 0], p2[:, 1]) + sign * np.arccos(cos_a)
        p1 = l1 * np.stack([-np.sin(phi1), np.cos(phi1)], axis=1)
        phi2 = np.arctan2(-(p2[:, 0] - p1[:, 0]), p2[:, 1] - p1[:, 1])
        out.append(np.stack([phi1, phi2 - phi1, phi3 - phi2], axis=1))
    q = np.angle(np.exp(1j * np.concatenate(out)))  # wrapped to (-pi, pi]
    lo, hi = task.state_bounds
    tip_err = np.linalg.norm(task.joint_points_many(q)[:, -1] - goal, axis=1)
    keep = np.all((q >= lo) & (q <= hi), axis=1) & (tip_err < 1e-9)
    q = q[keep]
    return np.asarray(q[~task.in_collision_many(q)])


def nearest_goal_configuration(task: Arm3Reach) -> FloatArray:
    """The member of :func:`goal_family` nearest to the start in straight-line time (3,) [rad].

    Raises
    ------
    ConfigError
        If no collision-free configuration puts the tip at the goal.
    """
    q = goal_family(task)
    if q.shape[0] == 0:
        raise ConfigError(f"no collision-free configuration reaches the goal {task.goal} of "
                          f"{task.name!r}")
    time = np.max(np.abs(q - np.asarray(task.start)), axis=1) / task.max_joint_speed
    return np.asarray(q[int(np.argmin(time))])
