"""Task registry: ``make_task(name, **options)`` builds every task of the thesis by name.

Task modules are imported on first use, so building a point-mass task does not load the
rigid-body models.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, overload

from ocskills.core.exceptions import ConfigError
from ocskills.core.registry import Registry

if TYPE_CHECKING:  # the task modules are imported on first use only
    from ocskills.tasks.arm3_reach import Arm3Reach
    from ocskills.tasks.balance2 import Balance2Push
    from ocskills.tasks.balance4 import Balance4Push
    from ocskills.tasks.base import EpisodicTask
    from ocskills.tasks.cannon import CannonTask
    from ocskills.tasks.puddle_dynamic import DynamicPuddleWorld
    from ocskills.tasks.puddle_static import StaticPuddleWorld
    from ocskills.tasks.swingup import AcrobotSwingUp, DoublePendulumSwingUp, PendulumSwingUp
    from ocskills.tasks.viapoint import ViaPointTask



class TaskEntry(NamedTuple):
    """Where a task class lives and the keyword arguments fixed by its name."""

    module: str
    cls: str
    fixed: dict[str, Any]


#: The tasks of the thesis, in the order of its chapters.
TASKS: Registry[TaskEntry] = Registry("task", sort=False)


def register_task(
    name: str, module: str, cls: str, fixed: dict[str, Any] | None = None, *, replace: bool = False
) -> TaskEntry:
    """Make ``make_task(name)`` build ``module.cls(**fixed, **options)``.

    The module is imported when the task is first built, not now.
    """
    return TASKS.add(name, TaskEntry(module, cls, dict(fixed or {})), replace=replace)


for _name, _module, _cls, _fixed in (
    ("pendulum-swingup", "ocskills.tasks.swingup", "PendulumSwingUp", {}),
    ("acrobot-swingup", "ocskills.tasks.swingup", "AcrobotSwingUp", {}),
    ("double-pendulum-swingup", "ocskills.tasks.swingup", "DoublePendulumSwingUp", {}),
    ("puddle-static", "ocskills.tasks.puddle_static", "StaticPuddleWorld", {}),
    ("puddle-dynamic-2d", "ocskills.tasks.puddle_dynamic", "DynamicPuddleWorld", {"dim": 2}),
    ("puddle-dynamic-3d", "ocskills.tasks.puddle_dynamic", "DynamicPuddleWorld", {"dim": 3}),
    ("viapoint-1d", "ocskills.tasks.viapoint", "ViaPointTask", {}),
    ("balance2-push", "ocskills.tasks.balance2", "Balance2Push", {}),
    ("balance4-push", "ocskills.tasks.balance4", "Balance4Push", {}),
    ("cannon", "ocskills.tasks.cannon", "CannonTask", {}),
    ("arm3-reach", "ocskills.tasks.arm3_reach", "Arm3Reach", {}),
):
    register_task(_name, _module, _cls, _fixed)


def task_names() -> tuple[str, ...]:
    """Names accepted by :func:`make_task`."""
    return TASKS.names()


def task_class(name: str) -> type:
    """The class behind a task name.

    Raises
    ------
    UnknownNameError
        If ``name`` is not one of :func:`task_names`.
    """
    entry = TASKS.get(name)
    cls_obj: type = getattr(importlib.import_module(entry.module), entry.cls)
    return cls_obj


def task_options(name: str) -> tuple[str, ...]:
    """Option names accepted by ``make_task(name, ...)``."""
    cls = task_class(name)
    fixed = TASKS.get(name).fixed
    return tuple(
        f.name for f in dataclasses.fields(cls) if f.init and f.name not in fixed
    )


@overload
def make_task(name: Literal["pendulum-swingup"], **options: Any) -> PendulumSwingUp: ...
@overload
def make_task(name: Literal["acrobot-swingup"], **options: Any) -> AcrobotSwingUp: ...
@overload
def make_task(
    name: Literal["double-pendulum-swingup"], **options: Any
) -> DoublePendulumSwingUp: ...
@overload
def make_task(name: Literal["puddle-static"], **options: Any) -> StaticPuddleWorld: ...
@overload
def make_task(
    name: Literal["puddle-dynamic-2d", "puddle-dynamic-3d"], **options: Any
) -> DynamicPuddleWorld: ...
@overload
def make_task(name: Literal["viapoint-1d"], **options: Any) -> ViaPointTask: ...
@overload
def make_task(name: Literal["balance2-push"], **options: Any) -> Balance2Push: ...
@overload
def make_task(name: Literal["balance4-push"], **options: Any) -> Balance4Push: ...
@overload
def make_task(name: Literal["cannon"], **options: Any) -> CannonTask: ...
@overload
def make_task(name: Literal["arm3-reach"], **options: Any) -> Arm3Reach: ...
@overload
def make_task(name: str, **options: Any) -> EpisodicTask | CannonTask: ...


def make_task(name: str, **options: Any) -> EpisodicTask | CannonTask:
    """Build a task by name with its thesis defaults, overridden by ``options``.

    Parameters
    ----------
    name : str
        One of :func:`task_names`.
    **options
        Keyword options of the task class (see :func:`task_options`).

    Raises
    ------
    UnknownNameError
        Unknown task name (the message lists the valid names).
    ConfigError
        Unknown option or invalid option value.

    Returns
    -------
    EpisodicTask or CannonTask
        The task; type checkers see the concrete class of each literal name.
    """
    cls = task_class(name)
    valid = task_options(name)
    bad = sorted(set(options) - set(valid))
    if bad:
        raise ConfigError(
            f"task {name!r} has no option(s) {', '.join(bad)}; valid options: {', '.join(valid)}"
        )
    task: EpisodicTask | CannonTask = cls(**TASKS.get(name).fixed, **options)
    return task
