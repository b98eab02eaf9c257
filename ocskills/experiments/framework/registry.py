"""The registry of experiments.

Experiments register themselves when their module is imported, either with the decorator form
(on a zero-argument factory) or explicitly::

    @register
    def my_experiment() -> Experiment:
        return Experiment(name="my-exp", ...)

    register(Experiment(name="other-exp", ...))

Built-in experiments live in the chapter packages of :mod:`ocskills.experiments`; the modules
listed in :data:`BUILTIN_MODULES` are imported the first time the registry is queried.
Experiments outside the package are made known with :func:`load_plugin` (``ocskills --plugin
MODULE_OR_FILE``).
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import overload

from ocskills.core.exceptions import ConfigError
from ocskills.core.registry import Registry
from ocskills.experiments.framework.experiment import Experiment

BUILTIN_MODULES = (
    "ocskills.experiments.validation.models_crosscheck",
    "ocskills.experiments.validation.control_validation",
    "ocskills.experiments.ch08_pmp.viapoint.experiment",
    "ocskills.experiments.ch08_pmp.balance4.experiment",
    "ocskills.experiments.demo.experiment",
    "ocskills.experiments.ch03_graphs.puddle",
    "ocskills.experiments.ch03_graphs.reward_prediction",
    "ocskills.experiments.ch03_graphs.arm3",
    "ocskills.experiments.ch03_graphs.dynamic_puddle",
    "ocskills.experiments.ch04_lawer.pendulum",
    "ocskills.experiments.ch04_lawer.acrobot",
    "ocskills.experiments.ch04_lawer.puddle",
    "ocskills.experiments.ch06_synergies.linearity",
    "ocskills.experiments.ch06_synergies.surfboard",
    "ocskills.experiments.ch06_synergies.single_support",
    "ocskills.experiments.ch06_synergies.robustness",
    "ocskills.experiments.ch06_synergies.vs_jpi",
    "ocskills.experiments.ch10_vip.cannon",
    "ocskills.experiments.ch10_vip.balance2_single",
    "ocskills.experiments.ch10_vip.balance2_multi",
    "ocskills.experiments.ch10_vip.balance4_random",
    "ocskills.experiments.ch07_templates.swingup1",
    "ocskills.experiments.ch07_templates.swingup2",
    "ocskills.experiments.ch07_templates.balance2",
    "ocskills.experiments.ch09_policy_search.benchmark",
)

#: Every experiment known to ``ocskills reproduce``.
EXPERIMENTS: Registry[Experiment] = Registry("experiment", BUILTIN_MODULES)


@overload
def register(experiment: Experiment, *, replace: bool = False) -> Experiment: ...


@overload
def register(
    experiment: Callable[[], Experiment], *, replace: bool = False
) -> Callable[[], Experiment]: ...


def register(
    experiment: Experiment | Callable[[], Experiment], *, replace: bool = False
) -> Experiment | Callable[[], Experiment]:
    """Add an experiment to the registry.

    Parameters
    ----------
    experiment : Experiment or callable
        The experiment, or a zero-argument factory returning one (decorator use); the factory
        is called once, now, and returned unchanged.
    replace : bool
        Allow replacing an experiment already registered under the same name.

    Returns
    -------
    Experiment or callable
        ``experiment`` itself.

    Raises
    ------
    ConfigError
        If the name is taken (and ``replace`` is false) or the factory returns no Experiment.
    """
    exp = experiment if isinstance(experiment, Experiment) else experiment()
    if not isinstance(exp, Experiment):
        raise ConfigError(f"register() needs an Experiment or a factory of one, got {exp!r}")
    EXPERIMENTS.add(exp.name, exp, replace=replace)
    return experiment


def unregister(name: str) -> None:
    """Remove ``name`` from the registry (no error if absent); meant for tests."""
    EXPERIMENTS.remove(name)


def experiment_names() -> tuple[str, ...]:
    """Names of all registered experiments, sorted."""
    return EXPERIMENTS.names()


def get_experiment(name: str) -> Experiment:
    """The experiment registered as ``name``.

    Raises
    ------
    UnknownNameError
        If no experiment has that name; the message lists the valid names.
    """
    return EXPERIMENTS.get(name)


def all_experiments() -> list[Experiment]:
    """All registered experiments, sorted by name."""
    return [EXPERIMENTS.get(n) for n in experiment_names()]


def load_plugin(spec: str | os.PathLike[str]) -> ModuleType:
    """Import a module that registers experiments.

    Parameters
    ----------
    spec : str or path
        An importable module name (``"mypackage.my_experiments"``) or the path of a ``.py``
        file. A file's folder is put on ``sys.path`` and the file imported under its stem, so
        worker processes (which inherit ``sys.path``) can import the trial functions too.

    Raises
    ------
    ConfigError
        If the module cannot be found or fails to import.
    """
    text = os.fspath(spec)
    try:
        if text.endswith(".py") or os.sep in text:
            path = Path(text).resolve()
            if not path.is_file():
                raise ConfigError(f"plugin file {text!r} does not exist")
            folder, stem = str(path.parent), path.stem
            loaded = sys.modules.get(stem)
            if loaded is not None:
                if Path(getattr(loaded, "__file__", "") or "").resolve() == path:
                    return loaded
                raise ConfigError(
                    f"plugin file {text!r}: a different module named {stem!r} is already "
                    "imported; rename the file"
                )
            if folder not in sys.path:
                sys.path.insert(0, folder)
            return importlib.import_module(stem)
        return importlib.import_module(text)
    except ConfigError:
        raise
    except ImportError as exc:
        raise ConfigError(f"cannot import experiment plugin {text!r}: {exc}") from exc
