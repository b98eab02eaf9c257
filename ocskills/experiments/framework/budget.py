"""Run configuration: experiment, budget (with overrides), root seed, trial count, hash, seeds.

The configuration hash identifies a run for resuming: trial files carry it, and a folder that
holds trials of another configuration is never mixed with the current one. Overrides
(``--set KEY=VALUE``, :mod:`ocskills.experiments.framework.overrides`) change the budget's sizes
and so
the hash; a run without overrides has the same hash as before overrides existed.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import spawn_seeds
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.overrides import apply_overrides, format_assignments
from ocskills.experiments.framework.schema import check_schema, machine_limit


def config_flag(config: Mapping[str, Any], key: str, default: bool) -> bool:
    """The boolean option ``config[key]`` (``default`` if absent).

    Raises
    ------
    ConfigError
        The value is not ``true``/``false`` (e.g. ``--set key=1``).
    """
    value = config.get(key, default)
    if not isinstance(value, bool):
        raise ConfigError(f"{key} must be true or false, got {value!r}")
    return value


#: Memory one trial may need in the runner [bytes]: its seed, record and file (for the bound).
TRIAL_BYTES = 2**20
#: Largest root seed (numpy's ``SeedSequence`` takes any; 63 bits are plenty).
MAX_SEED = 2**63 - 1


def max_trials() -> int:
    """The largest trial count this machine can hold (``TRIAL_BYTES`` per trial)."""
    return machine_limit(TRIAL_BYTES)


def _check_int(name: str, value: object, minimum: int, maximum: int) -> int:
    """``value`` as an int in ``[minimum, maximum]`` or a :class:`ConfigError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value}")
    if value > maximum:
        raise ConfigError(f"{name} must be an integer <= {maximum}, got {value}")
    return int(value)


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines the numbers of a run.

    Attributes
    ----------
    experiment : str
        Experiment name.
    budget : str
        Budget name (``smoke``, ``default`` or ``paper``).
    seed : int
        Root seed; trial ``i`` gets ``spawn_seeds(seed, n_trials)[i]``.
    n_trials : int
        Number of trials.
    sizes : mapping
        The budget's sizes with the overrides applied (JSON-able).
    overrides : mapping
        The overrides the user gave (key -> value after type conversion), ``trials``
        included; recorded in the stored configuration but not hashed (``sizes`` and
        ``n_trials`` hold their effect).
    """

    experiment: str
    budget: str
    seed: int
    n_trials: int
    sizes: Mapping[str, Any]
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def create(
        cls,
        experiment: Experiment,
        budget: str,
        trials: int | None,
        seed: int,
        overrides: Mapping[str, Any] | None = None,
    ) -> RunConfig:
        """Validate the user's choices and build the configuration.

        ``overrides`` replace entries of the budget's sizes (see
        :func:`~ocskills.experiments.framework.overrides.apply_overrides`). ``overrides["trials"]``
        is
        the trial count, exactly as ``trials``; giving both with different values is an error.

        Raises
        ------
        UnknownNameError
            For a budget that is not ``smoke``, ``default`` or ``paper``, or an override key
            the budget does not hold.
        ConfigError
            For a trial count outside ``[1, max_trials()]``, a seed outside
            ``[0, MAX_SEED]``, a value the experiment's ``schema`` refuses, an override
            whose type does not fit the budget's value, ``trials`` and ``overrides["trials"]``
            that disagree, budget sizes that are not JSON-able, or a configuration the
            experiment's ``check_config`` refuses.
        """
        base = experiment.sizes(budget)
        where = f"experiment {experiment.name!r}, budget {budget!r}"
        changed = apply_overrides(base, overrides or {}, where)
        n_max = max_trials()
        if "trials" in changed:
            set_trials = _check_int("trials", changed["trials"], 1, n_max)
            if trials is not None and _check_int("trials", trials, 1, n_max) != set_trials:
                raise ConfigError(
                    f"trials is given twice, as {trials} (--trials) and {set_trials} "
                    "(--set trials=...); give one"
                )
            trials = set_trials
        sizes = {**base, **{k: v for k, v in changed.items() if k != "trials"}}
        n = (experiment.default_trials(budget) if trials is None
             else _check_int("trials", trials, 1, n_max))
        seed = _check_int("seed", seed, 0, MAX_SEED)
        config = cls(experiment.name, budget, seed, n, sizes, changed)
        config.hash  # noqa: B018 - fails early on sizes that are not JSON-able
        if experiment.schema is not None:
            check_schema(experiment.schema, sizes, where)
        if experiment.check_config is not None:
            experiment.check_config(config.trial_config)
        return config

    @property
    def trial_config(self) -> dict[str, Any]:
        """The ``config`` passed to ``run_trial`` and ``aggregate``: sizes, budget, trials."""
        return {**self.sizes, "budget": self.budget, "trials": self.n_trials}

    @property
    def trial_seeds(self) -> list[int]:
        """Seed of each trial; trial ``i``'s seed does not depend on executor or workers."""
        return spawn_seeds(self.seed, self.n_trials)

    def _identity(self) -> dict[str, Any]:
        """What determines the numbers: the hashed part of :meth:`as_dict`."""
        return {
            "experiment": self.experiment,
            "budget": self.budget,
            "seed": self.seed,
            "trials": self.n_trials,
            "sizes": dict(self.sizes),
        }

    def as_dict(self) -> dict[str, Any]:
        """JSON-able description, stored in every trial file and in ``results.json``.

        Keys ``experiment``, ``budget``, ``seed``, ``trials``, ``sizes`` (overrides applied)
        and ``overrides`` (what the user set, ``{}`` if nothing).
        """
        return {**self._identity(), "overrides": dict(self.overrides)}

    @property
    def hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the canonical JSON of :meth:`as_dict`.

        ``overrides`` are left out: their effect is in ``sizes`` and ``trials``.
        """
        try:
            text = json.dumps(self._identity(), sort_keys=True, separators=(",", ":"))
        except TypeError as exc:
            raise ConfigError(
                f"experiment {self.experiment!r}: budget {self.budget!r} sizes must be "
                f"JSON-able (numbers, strings, lists, dicts): {exc}"
            ) from exc
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def describe(self) -> str:
        """Human-readable one-liner, used in error messages."""
        text = (
            f"experiment {self.experiment!r}, budget {self.budget!r}, seed {self.seed}, "
            f"{self.n_trials} trials"
        )
        if self.overrides:
            text += ", set " + " ".join(format_assignments(self.overrides))
        return text

