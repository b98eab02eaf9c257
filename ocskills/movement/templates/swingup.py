r"""The swing-up templates of Table 7.1: 1-link (Sec. 7.5.1.1) and 2-link pendulum (7.5.1.2).

- ``m0`` (start): descending half of a positive peak, parameters ``(a0, o0, d0)``;
- ``m1`` / ``m3``: ascending half of a positive / negative peak, ``(a, o, d)``;
- ``m2`` / ``m4``: descending half, starting at the last torque ``u_t``, ``(o, d)``, state
  extended by ``u_t``;
- ``m5``: PD balancer ``-k1 w - k2 w'``, ``(k1, k2)``, runs 20 s and ends the episode.

After ``m0`` the peaks follow in the order ``m3, m4, m1, m2, m3, ...``; ``m5`` may be chosen
instead after every template (``balance_after="any"``) or only after a finished peak, i.e. after
``m0``, ``m2``, ``m4`` (``"peak_ends"``).

For the 2-link pendulum (``n_joints=2``) every peak template has a height and an offset per
joint (``(a1, o1, a2, o2, d)``, 5 parameters; m2/m4 ``(o1, o2, d)``, 3) and m5 two 2 x 2 gain
matrices, ``u = -K1 wrap(q) - K2 qd`` (8 parameters); both joints share the duration and the sign
of the peak (m3 = -m1).
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.movement.templates.template import PDBalancer, SigmoidTemplate
from ocskills.movement.templates.template_set import TemplateSet

#: Readings of when m5 may follow (README, "Motion templates (ch. 7)").
BALANCE_AFTER = ("any", "peak_ends")

#: Parameter boxes (lower, upper) of the swing-up templates (our choice; the thesis gives
#: none): heights up to the 5 Nm torque limit [Nm], offsets, durations [s], PD gains.
SWINGUP_BOUNDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "peak": ((0.0, 0.1, 0.05), (5.0, 10.0, 2.0)),          # (a, o, d): m0, m1, m3
    "from_last_torque": ((0.1, 0.05), (10.0, 2.0)),        # (o, d): m2, m4
    "balancer": ((0.0, 0.0), (50.0, 20.0)),                # (k1, k2): m5
}

#: Parameter boxes of the 2-link swing-up templates (ours): heights up to the 10 Nm limit, the
#: second joint's height of either sign (relative to the peak's sign), gains around the upright
#: LQR gains of the model (K1 about [[38, 10], [10, 8]], K2 about [[14, 4], [4, 2]]).
SWINGUP2_BOUNDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "peak": ((0.0, 0.1, -10.0, 0.1, 0.05), (10.0, 10.0, 10.0, 10.0, 2.0)),
    "from_last_torque": ((0.1, 0.1, 0.05), (10.0, 10.0, 2.0)),
    "balancer": ((-20.0,) * 4 + (-10.0,) * 4, (150.0,) * 4 + (50.0,) * 4),
}

#: The predefined order of the peak templates after m0 (Sec. 7.5.1.1).
PEAK_ORDER = (3, 4, 1, 2)


def swingup_templates(
    balance_after: str = "any", start_reading: str = "start", hold: float = 20.0,
    n_joints: int = 1,
) -> TemplateSet:
    """The six templates ``m0 .. m5`` of Table 7.1 with their successor relation.

    Parameters
    ----------
    balance_after : {"any", "peak_ends"}
        Where ``m5`` is allowed (module docstring).
    start_reading : {"start", "height"}
        How ``u_t`` gives the height of m2/m4
        (:func:`~ocskills.movement.templates.profiles.height_from_last_torque`).
    hold : float
        Duration of m5 [s].
    n_joints : {1, 2}
        The 1-link (:data:`SWINGUP_BOUNDS`) or the 2-link set (:data:`SWINGUP2_BOUNDS`).

    Raises
    ------
    ConfigError
        For an unknown reading or number of joints.
    """
    if balance_after not in BALANCE_AFTER:
        raise ConfigError(
            f"unknown balance_after {balance_after!r}; valid: {', '.join(BALANCE_AFTER)}"
        )
    if n_joints not in (1, 2):
        raise ConfigError(f"swing-up template sets exist for 1 or 2 joints, got {n_joints}")
    bounds = SWINGUP_BOUNDS if n_joints == 1 else SWINGUP2_BOUNDS
    lo, hi = (np.array(b) for b in bounds["peak"])
    lo2, hi2 = (np.array(b) for b in bounds["from_last_torque"])
    lo5, hi5 = (np.array(b) for b in bounds["balancer"])
    n = n_joints
    templates = (
        SigmoidTemplate("m0", "descending", 1.0, lo, hi, n_joints=n),
        SigmoidTemplate("m1", "ascending", 1.0, lo, hi, n_joints=n),
        SigmoidTemplate("m2", "descending", 1.0, lo2, hi2, from_last_torque=True,
                        start_reading=start_reading, n_joints=n),
        SigmoidTemplate("m3", "ascending", -1.0, lo, hi, n_joints=n),
        SigmoidTemplate("m4", "descending", -1.0, lo2, hi2, from_last_torque=True,
                        start_reading=start_reading, n_joints=n),
        PDBalancer("m5", lo5, hi5, hold=hold, n_joints=n),
    )
    balance_ok = {0, 1, 2, 3, 4} if balance_after == "any" else {0, 2, 4}
    nxt = {0: PEAK_ORDER[0]}
    nxt.update({PEAK_ORDER[i]: PEAK_ORDER[(i + 1) % 4] for i in range(4)})
    successors: dict[int, tuple[int, ...]] = {
        p: (nxt[p], 5) if p in balance_ok else (nxt[p],) for p in range(5)
    }
    successors[5] = ()
    return TemplateSet(templates, start=0, successors=successors, n_u=n)
