r"""The three template problems of ch. 7.5: templates, initial distributions and observations.

A :class:`TemplateProblem` bundles what a template learner needs beyond its budget: the
template set, the initial parameter distribution ``N(mean, std^2)`` of every template ("set
intuitively and by no means optimal", Sec. 7.5: ours), the observation of the task state
(wrapped angles for the swing-ups) and its size ``n_s``.

- :func:`swingup1_problem`: the Table 7.1 templates on the pendulum (Sec. 7.5.1.1);
- :func:`swingup2_problem`: the 2-link versions on the 2-link pendulum (Sec. 7.5.1.2);
- :func:`balance2_problem`: ``m0`` / ``m1`` of the 2-link balancing (Sec. 7.5.2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocskills.core.types import FloatArray
from ocskills.learn.value import WrappedAngles
from ocskills.learn.value.collect import Observation, identity
from ocskills.movement.templates import TemplateSet, balance_templates, swingup_templates

#: Initial parameter distributions (mean, std) of the 1-link swing-up templates (ours): strong,
#: fairly sharp half peaks of about half a second, moderate PD gains.
INITIAL: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "peak": ((4.0, 5.0, 0.5), (1.0, 2.5, 0.25)),          # (a, o, d): m0, m1, m3
    "from_last_torque": ((5.0, 0.5), (2.5, 0.25)),        # (o, d): m2, m4
    "balancer": ((25.0, 8.0), (10.0, 4.0)),               # (k1, k2): m5
}

#: ... of the 2-link swing-up templates (ours): the first joint as in :data:`INITIAL` scaled to
#: the 10 Nm limit, the second joint's height around 0, the balancer around the upright LQR gains.
INITIAL2: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "peak": ((8.0, 5.0, 0.0, 5.0, 0.5), (2.0, 2.5, 4.0, 2.5, 0.25)),   # (a1, o1, a2, o2, d)
    "from_last_torque": ((5.0, 5.0, 0.5), (2.5, 2.5, 0.25)),         # (o1, o2, d)
    "balancer": ((40.0, 10.0, 10.0, 8.0, 14.0, 4.0, 4.0, 2.0),       # K1, K2 row-major
                 (15.0, 5.0, 5.0, 4.0, 5.0, 2.0, 2.0, 1.0)),
}

#: ... of the balancing templates (ours): around the upright LQR gains of the balancer, the
#: set-point a slight forward lean with a bent hip, half a second.
INITIAL_BALANCE: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "regulator": ((1250.0, 350.0, -1600.0, 60.0, 460.0, 140.0, -570.0, -50.0),
                  (400.0, 150.0, 500.0, 100.0, 150.0, 50.0, 200.0, 50.0)),
    "set_point": ((1250.0, 350.0, -1600.0, 60.0, 460.0, 140.0, -570.0, -50.0, 0.0, 0.6, 0.5),
                  (400.0, 150.0, 500.0, 100.0, 150.0, 50.0, 200.0, 50.0, 0.15, 0.4, 0.25)),
}


@dataclass(frozen=True)
class TemplateProblem:
    """A template set with its initial distributions and the observation of the task state.

    Attributes
    ----------
    templates : TemplateSet
        The templates and successors.
    initial : tuple of (ndarray, ndarray)
        ``(mean, std)``, each (k_p,), of every template's initial parameter distribution.
    observe : Observation
        Task state -> observation ``s`` (n_s,).
    n_s : int
        Observation size (decision states are ``[s, u_t]``).
    """

    templates: TemplateSet
    initial: tuple[tuple[FloatArray, FloatArray], ...]
    observe: Observation
    n_s: int


def _distributions(
    templates: TemplateSet, kinds: Mapping[str, tuple[tuple[float, ...], tuple[float, ...]]],
    kind_of: Mapping[int, str],
) -> tuple[tuple[FloatArray, FloatArray], ...]:
    return tuple((np.array(kinds[kind_of[p]][0]), np.array(kinds[kind_of[p]][1]))
                 for p in range(len(templates)))


_SWINGUP_KINDS = {0: "peak", 1: "peak", 2: "from_last_torque", 3: "peak",
                  4: "from_last_torque", 5: "balancer"}


def swingup1_problem(config: Mapping[str, Any]) -> TemplateProblem:
    """Table 7.1 on the pendulum (keys ``balance_after``, ``start_reading``, ``balance_hold``)."""
    templates = swingup_templates(str(config["balance_after"]), str(config["start_reading"]),
                                  hold=float(config["balance_hold"]))
    return TemplateProblem(templates, _distributions(templates, INITIAL, _SWINGUP_KINDS),
                           WrappedAngles(1), 2)


def swingup2_problem(config: Mapping[str, Any]) -> TemplateProblem:
    """The 2-link swing-up templates of Sec. 7.5.1.2 on the 2-link pendulum."""
    templates = swingup_templates(str(config["balance_after"]), str(config["start_reading"]),
                                  hold=float(config["balance_hold"]), n_joints=2)
    return TemplateProblem(templates, _distributions(templates, INITIAL2, _SWINGUP_KINDS),
                           WrappedAngles(2), 4)


def balance2_problem(config: Mapping[str, Any]) -> TemplateProblem:
    """``m0`` / ``m1`` of Sec. 7.5.2 (``m0`` holds ``balance_hold`` seconds)."""
    templates = balance_templates(hold=float(config["balance_hold"]))
    kinds = {0: "regulator", 1: "set_point"}
    return TemplateProblem(templates, _distributions(templates, INITIAL_BALANCE, kinds),
                           identity, 4)
