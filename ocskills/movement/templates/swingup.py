r"""The swing-up template set of Table 7.1 for the 1-link pendulum (Sec. 7.5.1.1).

- ``m0`` (start): descending half of a positive peak, parameters ``(a0, o0, d0)``;
- ``m1`` / ``m3``: ascending half of a positive / negative peak, ``(a, o, d)``;
- ``m2`` / ``m4``: descending half, starting at the last torque ``u_t``, ``(o, d)``, state
  extended by ``u_t``;
- ``m5``: PD balancer ``-k1 w - k2 w'``, ``(k1, k2)``, runs 20 s and ends the episode.

After ``m0`` the peaks follow in the order ``m3, m4, m1, m2, m3, ...``; ``m5`` may be chosen
instead after every template (``balance_after="any"``) or only after a finished peak, i.e. after
``m0``, ``m2``, ``m4`` (``"peak_ends"``).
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

#: The predefined order of the peak templates after m0 (Sec. 7.5.1.1).
PEAK_ORDER = (3, 4, 1, 2)


def swingup_templates(
    balance_after: str = "any", start_reading: str = "start", hold: float = 20.0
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

    Raises
    ------
    ConfigError
        For an unknown reading.
    """
    if balance_after not in BALANCE_AFTER:
        raise ConfigError(
            f"unknown balance_after {balance_after!r}; valid: {', '.join(BALANCE_AFTER)}"
        )
    lo, hi = (np.array(b) for b in SWINGUP_BOUNDS["peak"])
    lo2, hi2 = (np.array(b) for b in SWINGUP_BOUNDS["from_last_torque"])
    lo5, hi5 = (np.array(b) for b in SWINGUP_BOUNDS["balancer"])
    templates = (
        SigmoidTemplate("m0", "descending", 1.0, lo, hi),
        SigmoidTemplate("m1", "ascending", 1.0, lo, hi),
        SigmoidTemplate("m2", "descending", 1.0, lo2, hi2, from_last_torque=True,
                        start_reading=start_reading),
        SigmoidTemplate("m3", "ascending", -1.0, lo, hi),
        SigmoidTemplate("m4", "descending", -1.0, lo2, hi2, from_last_torque=True,
                        start_reading=start_reading),
        PDBalancer("m5", lo5, hi5, hold=hold),
    )
    balance_ok = {0, 1, 2, 3, 4} if balance_after == "any" else {0, 2, 4}
    nxt = {0: PEAK_ORDER[0]}
    nxt.update({PEAK_ORDER[i]: PEAK_ORDER[(i + 1) % 4] for i in range(4)})
    successors: dict[int, tuple[int, ...]] = {
        p: (nxt[p], 5) if p in balance_ok else (nxt[p],) for p in range(5)
    }
    successors[5] = ()
    return TemplateSet(templates, start=0, successors=successors, n_u=1)
