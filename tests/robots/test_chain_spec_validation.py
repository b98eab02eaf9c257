"""Planar chain specs refuse malformed parameters with one clear error (issue 9, lower items)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ModelError, ShapeError
from ocskills.robots import LinkSpec, robot_spec
from ocskills.symbolic.model import SymbolicModel


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"length": "1"}, "length must be a number, got str '1'"),
    ({"mass": True}, "mass must be a number, got bool"),
    ({"com": float("nan")}, "com must be finite"),
    ({"mass": 0.0}, "mass and inertia must be > 0"),
    ({"direction": 2}, "direction must be"),
    ({"lower": -1.0}, "both joint limits or neither"),
    ({"lower": 1.0, "upper": -1.0}, "lower joint limit 1.0 > upper -1.0"),
    ({"lower": "a", "upper": 1.0}, "joint limits must be finite numbers"),
])
def test_link_spec_checks_its_fields(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"name": "l", "length": 1.0, "mass": 1.0, "com": 0.5,
                               "inertia": 0.1, **kwargs}
    with pytest.raises(ModelError, match=match):
        LinkSpec(**args)  # type: ignore[arg-type]


def test_with_parameters_needs_one_value_per_link() -> None:
    spec = robot_spec("acrobot")
    with pytest.raises(ShapeError, match=r"masses must have shape \(2,\), got shape \(1,\)"):
        spec.with_parameters(masses=[1.0])
    with pytest.raises(ShapeError, match=r"lengths must have shape \(2,\), got shape \(3,\)"):
        spec.with_parameters(lengths=[1.0, 1.0, 1.0])
    heavier = spec.with_parameters(masses=np.array([2.0, 3.0]))
    assert [link.mass for link in heavier.links] == [2.0, 3.0]


def test_discrete_refuses_text_time_steps() -> None:
    model = SymbolicModel.from_spec(robot_spec("pendulum"))
    with pytest.raises(ConfigError, match="dt must be a positive number"):
        model.discrete("0.01", "rk4")  # type: ignore[arg-type]
