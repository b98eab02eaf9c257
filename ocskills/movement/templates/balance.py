r"""The 2-link balancing template set of Sec. 7.5.2 (robot ``balancer2``, state ``[q, qd]``).

- ``m0``: the regulator to upright ``u = -K1 q - K2 qd`` (the 8 gains, two 2 x 2 matrices,
  row-major), like m5 of the swing-up; it runs for ``hold`` seconds and ends the episode;
- ``m1``: the regulator to a set-point ``u = -K1 (q - q*) - K2 qd`` for a duration ``d``,
  parameters ``(K1, K2, q*_ankle, q*_hip, d)`` (11).

At the first decision the agent chooses ``m0`` directly or ``m1``; ``m1`` is always followed by
``m0``.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.movement.templates.template import PDBalancer, SetPointRegulator
from ocskills.movement.templates.template_set import TemplateSet

#: Parameter boxes (lower, upper) of the balancing templates (ours; the thesis gives none):
#: gains around the upright LQR gains of the model (K1 about [[1250, 350], [-1600, 60]] Nm/rad,
#: K2 about [[460, 140], [-570, -50]] Nm s/rad), set-points inside the joint ranges of
#: Sec. 7.5.2 (ankle [-0.8, 0.4], hip [-0.1, 1.5] rad), durations in [0.05, 2] s.
BALANCE_BOUNDS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "regulator": ((-3000.0,) * 4 + (-1000.0,) * 4, (3000.0,) * 4 + (1000.0,) * 4),
    "set_point": ((-3000.0,) * 4 + (-1000.0,) * 4 + (-0.8, -0.1, 0.05),
                  (3000.0,) * 4 + (1000.0,) * 4 + (0.4, 1.5, 2.0)),
}


def balance_templates(hold: float = 5.0) -> TemplateSet:
    """``m0`` (regulator, ends the episode) and ``m1`` (set-point, then ``m0``) of Sec. 7.5.2.

    Parameters
    ----------
    hold : float
        Duration of ``m0`` [s] (the episode's remaining time: 5 s in Sec. 7.5.2).

    Raises
    ------
    ConfigError
        For ``hold <= 0``.
    """
    if not hold > 0.0:
        raise ConfigError(f"hold must be a duration > 0 [s], got {hold}")
    lo0, hi0 = (np.array(b) for b in BALANCE_BOUNDS["regulator"])
    lo1, hi1 = (np.array(b) for b in BALANCE_BOUNDS["set_point"])
    templates = (
        PDBalancer("m0", lo0, hi0, hold=hold, n_joints=2),
        SetPointRegulator("m1", lo1, hi1, n_joints=2),
    )
    return TemplateSet(templates, start=(0, 1), successors={0: (), 1: (0,)}, n_u=2)
