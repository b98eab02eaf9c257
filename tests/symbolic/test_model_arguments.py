"""SymbolicModel's constructors: default gravity, what ``from_spec`` passes on, the actuation rule.

Written against survivors of the first mutation run of ``symbolic/model.py``
(``docs/mutation/symbolic_costs_dynamics.md``). The 1-link pendulum of ch. 4.5.1 has gravity
torque magnitude ``m g l |sin th|`` with ``m l = 1 kg m`` (a 2 kg point mass at 0.5 m), so
``|g(th)| = g |sin th|`` exactly up to round-off (1e-12).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ocskills.robots.catalog import pendulum
from ocskills.robots.urdf import parse_urdf
from ocskills.symbolic.model import SymbolicModel

TH = np.array([0.3])


def test_default_gravity_is_9_81() -> None:
    spec = pendulum()
    text = spec.to_urdf()
    for model in (SymbolicModel(parse_urdf(text)), SymbolicModel.from_urdf(text),
                  SymbolicModel.from_spec(spec)):
        assert model.gravity == 9.81
        assert abs(model.gravity_torque(TH)[0]) == pytest.approx(9.81 * np.sin(0.3), rel=1e-12)


def test_from_spec_passes_gravity_and_name_on() -> None:
    spec = dataclasses.replace(pendulum(), gravity=3.7, name="moon_pendulum")
    model = SymbolicModel.from_spec(spec)
    assert model.name == "moon_pendulum"
    assert abs(model.gravity_torque(TH)[0]) == pytest.approx(3.7 * np.sin(0.3), rel=1e-12)
    assert model.n_u == 1 and model.torque_limits.tolist() == [5.0]


def test_any_positive_effort_makes_a_joint_actuated() -> None:
    # effort 0.5 Nm (below 1) is actuated; effort 0 is not
    link = dataclasses.replace(pendulum().links[0], effort=0.5)
    model = SymbolicModel.from_urdf(dataclasses.replace(pendulum(), links=(link,)).to_urdf())
    assert model.n_u == 1 and model.torque_limits.tolist() == [0.5]
    free = dataclasses.replace(pendulum().links[0], effort=0.0)
    assert SymbolicModel.from_urdf(
        dataclasses.replace(pendulum(), links=(free,)).to_urdf()).n_u == 0
