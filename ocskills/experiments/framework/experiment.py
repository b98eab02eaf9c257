"""The :class:`Experiment` record: what a reproduction declares to the runner.

An experiment is a set of independent, seeded *trials* followed by an aggregation:

* ``run_trial(config, trial_index, seed) -> record`` is a pure function of its arguments. The
  record is a JSON-able dict with at least ``"metrics"`` (name -> number) and whatever arrays
  the figures need. It must be a module-level function (it is pickled by reference to run in
  worker processes).
* ``aggregate(records, config) -> metrics`` turns the records of all trials, in trial order,
  into the experiment's metrics (name -> number).
* ``make_figures(records, metrics, out_dir) -> paths`` draws PNG files into ``out_dir``
  (matplotlib, Agg backend; see :func:`ocskills.experiments.framework.figures.save_figure`).

``config`` is the budget's sizes (``experiment.budgets[budget]``, with the run's overrides,
``ocskills reproduce --set KEY=VALUE``, applied) plus the keys ``"budget"`` (the budget name)
and ``"trials"`` (the number of trials actually run).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.experiments.framework.schema import Schema, check_schema

#: Names of the budgets every experiment declares, from cheapest to most expensive.
BUDGET_NAMES: tuple[str, ...] = ("smoke", "default", "paper")

#: What a trial returns and what the runner stores: a JSON-able dict with ``"metrics"``.
TrialRecord = dict[str, Any]
#: ``run_trial(config, trial_index, seed) -> record``.
TrialFunction = Callable[[Mapping[str, Any], int, int], TrialRecord]
#: ``aggregate(records, config) -> metrics``.
AggregateFunction = Callable[[Sequence[TrialRecord], Mapping[str, Any]], Mapping[str, float]]
#: ``make_figures(records, metrics, out_dir) -> list of PNG paths written into out_dir``.
FigureFunction = Callable[[Sequence[TrialRecord], Mapping[str, float], Path], Sequence[Path]]
#: ``check_config(config)`` raises ConfigError for a configuration the trials cannot run.
ConfigCheck = Callable[[Mapping[str, Any]], None]

_NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_.-]*$")


def _no_figures(
    records: Sequence[TrialRecord], metrics: Mapping[str, float], out_dir: Path
) -> list[Path]:
    """Default ``make_figures``: draw nothing."""
    return []


@dataclass(frozen=True, eq=False)
class Experiment:
    """A registered reproduction: budgets, a seeded trial, an aggregation and figures.

    Parameters
    ----------
    name : str
        Registry name, lower case letters, digits, ``-``, ``_`` and ``.``
        (e.g. ``"pendulum-swingup"``); also the name of its results folder.
    description : str
        One line, shown by ``ocskills list``.
    budgets : mapping
        ``{"smoke": sizes, "default": sizes, "paper": sizes}``; each ``sizes`` is a mapping of
        plain JSON-able values (episodes, iterations, ...) and must hold ``"trials"``, the
        default number of trials (a positive int). ``smoke`` runs in seconds (tests),
        ``default`` in minutes on a laptop, ``paper`` uses the thesis' counts.
    run_trial : callable
        ``run_trial(config, trial_index, seed) -> dict``, pure and module-level (see module
        docstring).
    aggregate : callable
        ``aggregate(records, config) -> {metric name: number}``.
    make_figures : callable, optional
        ``make_figures(records, metrics, out_dir) -> [png paths inside out_dir]``.
    reference : mapping, optional
        Thesis values, metric name -> number (or a short text such as ``"~0.9"``), shown next
        to ours. Never copied into our metrics.
    thesis_location : str, optional
        Where the reference values come from, e.g. ``"ch. 4.5.1, fig. 4.6"``.
    check_config : callable, optional
        ``check_config(config)`` raises a :class:`~ocskills.core.exceptions.ConfigError` for a
        configuration (budget sizes with the user's overrides) the trials cannot run; the
        runner calls it before any work, so a bad ``--set`` value fails at once with a clear
        message instead of inside a worker.
    schema : mapping, optional
        Budget key -> :class:`~ocskills.experiments.framework.schema.Spec` (ranges, list
        lengths, dict keys); if given it must name every budget key but ``trials``, and the
        runner checks the sizes against it before ``check_config``.
    """

    name: str
    description: str
    budgets: Mapping[str, Mapping[str, Any]]
    run_trial: TrialFunction
    aggregate: AggregateFunction
    make_figures: FigureFunction = _no_figures
    reference: Mapping[str, float | str] = field(default_factory=dict)
    thesis_location: str = ""
    check_config: ConfigCheck | None = None
    schema: Schema | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME_RE.match(self.name):
            raise ConfigError(
                f"experiment name must be lower case letters, digits, '-', '_' or '.', "
                f"got {self.name!r}"
            )
        if not isinstance(self.description, str) or "\n" in self.description.strip():
            raise ConfigError(f"experiment {self.name!r}: description must be one line of text")
        missing = [b for b in BUDGET_NAMES if b not in self.budgets]
        extra = [b for b in self.budgets if b not in BUDGET_NAMES]
        if missing or extra:
            raise ConfigError(
                f"experiment {self.name!r} must declare exactly the budgets "
                f"{', '.join(BUDGET_NAMES)}; missing {missing}, unexpected {extra}"
            )
        for budget, sizes in self.budgets.items():
            if not isinstance(sizes, Mapping):
                raise ConfigError(
                    f"experiment {self.name!r}: budget {budget!r} must be a mapping of sizes, "
                    f"got {type(sizes).__name__}"
                )
            n = sizes.get("trials")
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ConfigError(
                    f"experiment {self.name!r}: budget {budget!r} must hold 'trials', a positive "
                    f"int, got {n!r}"
                )
            if "budget" in sizes:
                raise ConfigError(
                    f"experiment {self.name!r}: budget {budget!r} must not hold the key "
                    "'budget' (the runner adds it)"
                )
        for attr in ("run_trial", "aggregate", "make_figures"):
            if not callable(getattr(self, attr)):
                raise ConfigError(f"experiment {self.name!r}: {attr} must be callable")
        if self.check_config is not None and not callable(self.check_config):
            raise ConfigError(f"experiment {self.name!r}: check_config must be callable")
        if self.schema is not None:
            for budget, sizes in self.budgets.items():
                unchecked = [k for k in sizes if k != "trials" and k not in self.schema]
                if unchecked:
                    raise ConfigError(
                        f"experiment {self.name!r}: budget {budget!r} keys {unchecked} have no "
                        "entry in the schema"
                    )
                check_schema(self.schema, sizes, f"experiment {self.name!r}, budget {budget!r}")
        if self.check_config is not None:
            for sizes in self.budgets.values():  # the declared budgets must be valid themselves
                self.check_config(sizes)
        for key, value in self.reference.items():
            if isinstance(value, bool) or not isinstance(value, int | float | str):
                raise ConfigError(
                    f"experiment {self.name!r}: reference {key!r} must be a number or a short "
                    f"text, got {value!r}"
                )

    def sizes(self, budget: str) -> Mapping[str, Any]:
        """The sizes of ``budget``.

        Raises
        ------
        UnknownNameError
            If ``budget`` is not one of :data:`BUDGET_NAMES`.
        """
        if budget not in BUDGET_NAMES:
            raise UnknownNameError("budget", str(budget), BUDGET_NAMES)
        return self.budgets[budget]

    def default_trials(self, budget: str) -> int:
        """Number of trials of ``budget`` when ``--trials`` is not given."""
        return int(self.sizes(budget)["trials"])

    def budget_summary(self, budget: str) -> str:
        """The sizes of ``budget`` as ``"trials=3, episodes=100"``."""
        return ", ".join(f"{k}={v}" for k, v in self.sizes(budget).items())
