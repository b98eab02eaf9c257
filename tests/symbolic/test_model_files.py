"""The committed URDFs equal the specs; loading and validation errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from ocskills.core.exceptions import ModelError, UnknownNameError
from ocskills.paths import models_dir
from ocskills.robots.catalog import robot_names, robot_spec
from ocskills.robots.model_files import load_urdf_text, validate_urdf_text, write_models


@pytest.mark.parametrize("name", robot_names())
def test_committed_urdf_equals_spec(name: str) -> None:
    # The file under models/ must be exactly what the one source of truth generates;
    # regenerate with ocskills.robots.model_files.write_models() if this fails.
    committed = (models_dir() / f"{name}.urdf").read_text(encoding="utf-8")
    assert committed == robot_spec(name).to_urdf()
    validate_urdf_text(committed)


def test_write_models_writes_every_robot(tmp_path: Path) -> None:
    paths = write_models(tmp_path)
    assert [p.name for p in paths] == [f"{n}.urdf" for n in robot_names()]
    for name, path in zip(robot_names(), paths, strict=True):
        assert path.read_text(encoding="utf-8") == robot_spec(name).to_urdf()
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_load_by_name_and_by_path(tmp_path: Path) -> None:
    assert load_urdf_text("acrobot") == robot_spec("acrobot").to_urdf()
    path = tmp_path / "mine.urdf"
    path.write_text(robot_spec("arm3").to_urdf(), encoding="utf-8")
    assert load_urdf_text(path) == robot_spec("arm3").to_urdf()
    assert load_urdf_text(str(path)) == robot_spec("arm3").to_urdf()


def test_load_errors(tmp_path: Path) -> None:
    with pytest.raises(UnknownNameError, match="valid robot names: acrobot"):
        load_urdf_text("no_such_robot")
    with pytest.raises(ModelError, match="no such model file .*built-in robots: pendulum"):
        load_urdf_text(tmp_path / "missing.urdf")


GOOD = robot_spec("pendulum").to_urdf()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot name='x'><link name='a'>", "malformed URDF XML"),
        ("not xml at all", "malformed URDF XML"),
        ("<mujoco/>", r"root element must be <robot>"),
        ("<robot name='x'/>", "has no <link>"),
        (GOOD.replace('<parent link="base"/>', '<parent link="nowhere"/>'),
         "parent link 'nowhere' does not exist"),
        (GOOD.replace('<child link="link_tip"/>', '<child link="ghost"/>'),
         "child link 'ghost' does not exist"),
        (GOOD.replace('<child link="link"/>', ""), r"has no <child link=...>"),
        (GOOD.replace('<mass value="2.0"/>', ""), "needs <inertial><mass"),
        (GOOD.replace('<mass value="2.0"/>', '<mass value="0"/>'), "positive mass"),
        (GOOD.replace('<mass value="2.0"/>', '<mass value="abc"/>'), "positive mass"),
        (GOOD.replace('ixx="1e-09"', 'ixx="-1.0"'), "ixx=...> must be a number >= 0"),
        (GOOD.replace('izz="1e-09"', 'izz="x"'), "izz=...> must be a number >= 0"),
    ],
)
def test_validate_rejects_malformed(text: str, message: str) -> None:
    with pytest.raises(ModelError, match=message):
        validate_urdf_text(text)


def test_validate_accepts_massless_fixed_frames() -> None:
    root = validate_urdf_text(GOOD)  # link_tip has no inertial: allowed for a fixed frame
    assert root.get("name") == "pendulum"
