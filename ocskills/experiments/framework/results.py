"""The results folder of one experiment: trial files, figures and ``results.json``.

Layout of ``OUT/NAME/``::

    .lock                    held by the running process (see :mod:`.lock`), removed at its end
    trials/trial_0000.json   one file per finished trial (written atomically as it finishes)
    results.json             written atomically once, at the end of a successful run
    *.png                    figures, moved in place just before results.json is written

A trial file holds ``{"format", "config_hash", "config", "trial_index", "seed",
"wall_time_s", "record"}`` (``config`` includes the run's ``overrides``). A restarted run
loads the finished trials whose ``config_hash`` matches and refuses (``ConfigError``) a folder
that holds another configuration.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError, OutputError, SolverError
from ocskills.core.io import atomic_write_json, ensure_dir, plain_json, read_json
from ocskills.experiments.framework.budget import RunConfig
from ocskills.experiments.framework.lock import FolderLock

TRIAL_FORMAT = 1
RESULTS_NAME = "results.json"
TRIALS_DIR = "trials"
_TRIAL_RE = re.compile(r"^trial_(\d+)\.json$")
FIGURES_PREFIX = ".figures-"


def figures_prefix() -> str:
    """Prefix ``.figures-PID-`` of the temporary figure folders of this process."""
    return f"{FIGURES_PREFIX}{os.getpid()}-"


@dataclass(frozen=True)
class TrialEntry:
    """A finished trial as stored: index, seed, time [s] and the (JSON-normalized) record."""

    index: int
    seed: int
    wall_time_s: float
    record: dict[str, Any]

    def as_result(self) -> dict[str, Any]:
        """The entry as listed in ``results.json["trials"]``."""
        return {
            "trial_index": self.index,
            "seed": self.seed,
            "wall_time_s": self.wall_time_s,
            **self.record,
        }


_RESERVED = ("trial_index", "seed", "wall_time_s")


def normalize_record(record: object, where: str) -> dict[str, Any]:
    """Check a trial record and return it as it will read back from JSON.

    Fresh and resumed trials are then indistinguishable for ``aggregate``: arrays become
    lists, numpy scalars Python numbers, NaN ``None``.

    Raises
    ------
    SolverError
        If the record is not a dict with a ``"metrics"`` dict of numbers, uses a reserved key
        or is not JSON-able.
    """
    if not isinstance(record, Mapping):
        raise SolverError(f"{where} returned {type(record).__name__}, expected a dict")
    metrics = record.get("metrics")
    if not isinstance(metrics, Mapping):
        raise SolverError(f"{where}: the record needs a 'metrics' dict (name -> number)")
    clash = [k for k in _RESERVED if k in record]
    if clash:
        raise SolverError(f"{where}: record keys {clash} are reserved for the runner")
    try:
        out: dict[str, Any] = json.loads(json.dumps(plain_json(record), allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise SolverError(f"{where}: the record is not JSON-able: {exc}") from exc
    check_metrics(out["metrics"], where)
    return out


def check_metrics(metrics: object, where: str) -> dict[str, float | None]:
    """``metrics`` as a dict name -> number (``None`` for NaN), or a :class:`SolverError`."""
    if not isinstance(metrics, Mapping):
        raise SolverError(f"{where}: metrics must be a dict name -> number, got {metrics!r}")
    out: dict[str, float | None] = {}
    for key, value in metrics.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise SolverError(f"{where}: metric {key!r} must be a number, got {value!r}")
        out[str(key)] = value
    return out


def _differences(stored: object, ours: Mapping[str, Any]) -> list[str]:
    """What differs between a stored configuration and this run's, entry by entry.

    Budget sizes are compared key by key (``samples 200 here, 300 in this run``); the
    ``overrides`` record is skipped, its effect shows in the sizes. Each difference is listed
    once.
    """
    if not isinstance(stored, dict):
        return []
    diff: list[str] = []
    for key, value in ours.items():
        old = stored.get(key)
        if key == "overrides" or old == value:
            continue
        if key == "sizes" and isinstance(old, dict) and isinstance(value, Mapping):
            for name in [*old, *(k for k in value if k not in old)]:
                if name in old and name in value and old[name] == value[name]:
                    continue
                here = repr(old[name]) if name in old else "unset"
                now = repr(value[name]) if name in value else "unset"
                diff.append(f"{name} {here} here, {now} in this run")
        else:
            diff.append(f"{key} {old!r} here, {value!r} in this run")
    # the budget's default trial count (sizes) repeats the run's when only the budget differs
    return list(dict.fromkeys(diff)) or ["different configuration hash"]


class ResultsFolder:
    """The folder ``OUT/NAME`` of one experiment run.

    Parameters
    ----------
    out_dir : path
        The ``--out`` folder.
    name : str
        Experiment name.
    """

    def __init__(self, out_dir: str | os.PathLike[str], name: str) -> None:
        self.path = Path(out_dir) / name
        self.trials_dir = self.path / TRIALS_DIR
        self.results_path = self.path / RESULTS_NAME
        self._created: list[Path] = []

    def prepare(self) -> None:
        """Create the folders and prove they are writable.

        The folders this call creates are remembered: :meth:`remove_if_empty` removes them
        again after a run that stored nothing.

        Raises
        ------
        OutputError
            If the folder cannot be created or written (checked with a probe file).
        """
        missing = []
        for folder in (self.trials_dir, *self.trials_dir.parents):
            if folder.exists():
                break
            missing.append(folder)
        ensure_dir(self.trials_dir)
        self._created = missing  # deepest first
        try:
            fd, probe = tempfile.mkstemp(prefix=".probe.", dir=self.trials_dir)
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            raise OutputError(
                f"output folder {str(self.path)!r} is not writable ({exc.strerror or exc}); "
                "choose another with --out"
            ) from exc

    def lock(self) -> FolderLock:
        """The exclusive lock of this folder (a context manager; see :class:`FolderLock`)."""
        return FolderLock(self.path)

    def remove_stale(self) -> list[Path]:
        """Remove what killed runs left: temporary files and figure folders; return them.

        Call it while holding :meth:`lock`: then no other run writes here, and every temporary
        file not named with this process' id (``.NAME.PID.XXXXXXXX.tmp``) or figure folder
        (``.figures-PID-XXXXXXXX``) is a leftover.
        """
        ours = str(os.getpid())
        removed: list[Path] = []
        for folder in (self.path, self.trials_dir):
            for stale in folder.glob(".*.tmp"):
                if stale.name.split(".")[-3:-2] != [ours]:
                    stale.unlink(missing_ok=True)
                    removed.append(stale)
        for stale in self.path.glob(f"{FIGURES_PREFIX}*"):
            if stale.is_dir() and not stale.name.startswith(figures_prefix()):
                shutil.rmtree(stale, ignore_errors=True)
                removed.append(stale)
        return removed

    def remove_if_empty(self) -> None:
        """Remove the folders :meth:`prepare` created if they are still empty."""
        for folder in self._created:
            with contextlib.suppress(OSError):  # not empty (or gone): keep it
                folder.rmdir()

    def trial_path(self, index: int) -> Path:
        """Path of trial ``index``'s file."""
        return self.trials_dir / f"trial_{index:04d}.json"

    def write_trial(self, config: RunConfig, entry: TrialEntry) -> Path:
        """Store one finished trial atomically."""
        return atomic_write_json(
            self.trial_path(entry.index),
            {
                "format": TRIAL_FORMAT,
                "config_hash": config.hash,
                "config": config.as_dict(),
                "trial_index": entry.index,
                "seed": entry.seed,
                "wall_time_s": entry.wall_time_s,
                "record": entry.record,
            },
        )

    def _mismatch(self, config: RunConfig, stored: object, what: str) -> ConfigError:
        found = "; ".join(_differences(stored, config.as_dict())) or "unknown configuration"
        return ConfigError(
            f"{what} in {str(self.path)!r} belongs to another run configuration ({found}); "
            "use another --out (or the same --budget, --trials, --seed and --set) or delete "
            "the folder"
        )

    def load_finished(self, config: RunConfig) -> dict[int, TrialEntry]:
        """The finished trials of ``config`` already on disk, by index.

        Unreadable trial files (which atomic writes should never leave) are ignored with a
        warning and recomputed.

        Raises
        ------
        ConfigError
            If a trial file or ``results.json`` comes from another configuration.
        """
        seeds = config.trial_seeds
        if self.results_path.is_file():
            try:
                stored = read_json(self.results_path)
            except (OSError, ValueError) as exc:
                warnings.warn(
                    f"ignoring the damaged {RESULTS_NAME} in {str(self.path)!r} ({exc}); it "
                    "is written again from the trial files at the end of this run",
                    stacklevel=2,
                )
                stored = {"config_hash": config.hash}
            if not isinstance(stored, dict) or stored.get("config_hash") != config.hash:
                old = stored.get("config") if isinstance(stored, dict) else None
                raise self._mismatch(config, old, RESULTS_NAME)
        found: dict[int, TrialEntry] = {}
        if not self.trials_dir.is_dir():
            return found
        for path in sorted(self.trials_dir.iterdir()):
            if not _TRIAL_RE.match(path.name):
                continue
            try:
                data = read_json(path)
                index, seed = int(data["trial_index"]), int(data["seed"])
                stored_hash, record = data["config_hash"], data["record"]
                wall = float(data["wall_time_s"])
            except (OSError, ValueError, KeyError, TypeError) as exc:
                warnings.warn(f"ignoring unreadable trial file {path}: {exc}", stacklevel=2)
                continue
            if stored_hash != config.hash:
                raise self._mismatch(config, data.get("config"), f"trial file {path.name!r}")
            consistent = 0 <= index < config.n_trials and path == self.trial_path(index)
            if not consistent or seeds[index] != seed:
                raise ConfigError(
                    f"trial file {str(path)!r} is inconsistent (index {index}, seed {seed}); "
                    "delete it or the folder"
                )
            found[index] = TrialEntry(index, seed, wall, record)
        return found

    def write_results(self, results: Mapping[str, Any]) -> Path:
        """Write ``results.json`` atomically."""
        return atomic_write_json(self.results_path, results)


def read_results(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """Read ``results.json`` from an experiment folder (``OUT/NAME``) or the file itself.

    Raises
    ------
    OutputError
        If there is no readable results file.
    """
    path = Path(folder)
    if path.is_dir():
        path = path / RESULTS_NAME
    try:
        data = read_json(path)
    except (OSError, ValueError) as exc:
        raise OutputError(f"cannot read results file {str(path)!r}: {exc}") from exc
    if not isinstance(data, dict):
        raise OutputError(f"results file {str(path)!r} does not hold a JSON object")
    return data


def trial_mean(records: Sequence[Mapping[str, Any]], key: str) -> float | None:
    """Mean of the metric ``key`` over the trial records that have a value (``None`` if none)."""
    vals = [r["metrics"][key] for r in records if r["metrics"].get(key) is not None]
    return float(np.mean(vals)) if vals else None


def trial_std(records: Sequence[Mapping[str, Any]], key: str) -> float | None:
    """Standard deviation of the metric ``key`` over the trial records that have a value."""
    vals = [r["metrics"][key] for r in records if r["metrics"].get(key) is not None]
    return float(np.std(vals)) if vals else None
