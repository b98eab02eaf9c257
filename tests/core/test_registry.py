"""The one registry mechanism (core.registry) and its three users: robots, tasks, experiments."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.registry import Registry
from ocskills.experiments.framework.registry import EXPERIMENTS
from ocskills.tasks.registry import TASKS, make_task, register_task, task_names
from ocskills.tasks.viapoint import ViaPointTask


def test_unknown_name_lists_the_valid_ones() -> None:
    reg: Registry[int] = Registry("widget")
    reg.add("b", 2)
    reg.add("a", 1)
    with pytest.raises(UnknownNameError, match=r"unknown widget 'c'; valid widget names: a, b"):
        reg.get("c")
    assert reg.names() == ("a", "b") and "a" in reg and len(reg) == 2


def test_taken_names_are_refused_unless_replaced() -> None:
    reg: Registry[object] = Registry("widget", sort=False)
    first, second = object(), object()
    reg.add("x", first)
    reg.add("x", first)  # the same entry again is no conflict
    with pytest.raises(ConfigError, match="already registered"):
        reg.add("x", second)
    reg.add("x", second, replace=True)
    assert reg.get("x") is second
    reg.remove("x")
    reg.remove("x")  # absent: no error
    assert reg.names() == ()
    with pytest.raises(ConfigError, match="non-empty string"):
        reg.add("", first)


def test_providers_are_imported_once_on_first_query(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    reg: Registry[str] = Registry("widget", ("ocskills_test_provider",))
    (tmp_path / "ocskills_test_provider.py").write_text(
        "from tests_registry_holder import REG\nREG.add('late', 'from the provider')\n")
    holder = type(sys)("tests_registry_holder")
    holder.REG = reg  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "tests_registry_holder", holder)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "ocskills_test_provider" not in sys.modules
    reg.add("early", "by hand")
    assert reg.get("early") == "by hand"  # no import needed for a name added by hand
    assert "ocskills_test_provider" not in sys.modules
    assert reg.names() == ("early", "late")
    monkeypatch.delitem(sys.modules, "ocskills_test_provider")


def test_a_failing_provider_is_retried_not_forgotten() -> None:
    reg: Registry[int] = Registry("widget", ("ocskills_no_such_provider_module",))
    for _ in range(2):  # the second query imports again and fails again
        with pytest.raises(ModuleNotFoundError, match="ocskills_no_such_provider_module"):
            reg.names()


def test_tasks_and_experiments_use_the_registry() -> None:
    assert task_names() == TASKS.names() and task_names()[0] == "pendulum-swingup"
    assert "ch8-viapoint" in EXPERIMENTS
    register_task("viapoint-short", "ocskills.tasks.viapoint", "ViaPointTask", {"duration": 0.3})
    try:
        task = make_task("viapoint-short")
        assert isinstance(task, ViaPointTask)
        assert task.duration == 0.3  # the fixed argument reaches the class
        with pytest.raises(ConfigError, match="already registered"):
            register_task("viapoint-short", "ocskills.tasks.viapoint", "ViaPointTask")
    finally:
        TASKS.remove("viapoint-short")
    with pytest.raises(UnknownNameError, match="pendulum-swingup"):
        make_task("viapoint-short")


def test_robot_catalogues_use_the_registry() -> None:
    from ocskills.robots.catalog import ROBOTS, robot_names, robot_spec, tree_robot_spec

    assert robot_names() == ROBOTS.names() == ("pendulum", "acrobot", "double_pendulum",
                                                "balancer2", "balancer4", "arm3")
    assert robot_spec("balancer4").name == "balancer4"
    assert tree_robot_spec("small_biped").floating_base
    with pytest.raises(UnknownNameError, match="valid robot names: acrobot, arm3"):
        robot_spec("hoap2")
    with pytest.raises(UnknownNameError, match="tree robot"):
        tree_robot_spec("pendulum")
