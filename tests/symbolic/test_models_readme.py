"""models/README.md documents every parameter of every robot, exactly as the specs hold them."""

from __future__ import annotations

import pytest

from ocskills.paths import models_dir
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.robots.model_files import parameter_table


@pytest.mark.parametrize("name", robot_names())
def test_readme_table_equals_spec(name: str) -> None:
    readme = (models_dir() / "README.md").read_text(encoding="utf-8")
    # regenerate the table with parameter_table(robot_spec(name)) if this fails
    assert parameter_table(robot_spec(name)) in readme
    assert f"### {name} - " in readme
