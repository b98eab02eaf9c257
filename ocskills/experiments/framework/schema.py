"""Budget schemas: what each budget key may hold, checked before any work.

An experiment declares one :class:`Spec` per budget key (``Experiment.schema``); the runner
checks the budget's sizes with the user's ``--set`` overrides against it before anything runs,
so a value of the right JSON type but bad content (``n_eval=0``, ``swingup=[]``, a dict with a
missing or extra key) is refused with one line naming the key, the value and what is valid.

Counts a user can pass are bounded by what the machine can hold: :class:`Count` takes the bytes
one unit costs (a roll-out, a time step, a trial) and allows at most
``machine_memory_bytes() // item_bytes`` units.
"""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeGuard

from ocskills.core.exceptions import ConfigError, UnknownNameError

_FALLBACK_MEMORY = 8 * 2**30  # [bytes] when the OS does not say


def machine_memory_bytes() -> int:
    """Physical memory of this machine [bytes] (8 GiB if the OS does not report it)."""
    try:
        pages, page = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return _FALLBACK_MEMORY
    return pages * page if pages > 0 and page > 0 else _FALLBACK_MEMORY


def machine_limit(item_bytes: int) -> int:
    """How many items of ``item_bytes`` bytes the machine's memory holds (at least 1)."""
    return max(1, machine_memory_bytes() // max(1, int(item_bytes)))


def _number(value: object) -> TypeGuard[int | float]:
    return not isinstance(value, bool) and isinstance(value, int | float)


class Spec(ABC):
    """What one budget value may be; :meth:`check` raises :class:`ConfigError` otherwise."""

    @abstractmethod
    def describe(self) -> str:
        """What is valid, e.g. ``"an integer in [1, 1000]"``."""

    @abstractmethod
    def valid(self, value: object) -> str | None:
        """``None`` if ``value`` fits, else the reason (names the part that does not)."""

    def check(self, name: str, value: object) -> None:
        """Raise :class:`ConfigError` naming ``name`` if ``value`` does not fit.

        Raises
        ------
        ConfigError
            The message reads ``"NAME must be DESCRIPTION, got VALUE"`` (plus the reason for a
            nested value).
        """
        reason = self.valid(value)
        if reason is not None:
            shown = repr(value)
            shown = shown if len(shown) <= 80 else shown[:77] + "..."
            extra = "" if reason == "" else f" ({reason})"
            raise ConfigError(f"{name} must be {self.describe()}, got {shown}{extra}")


@dataclass(frozen=True)
class Count(Spec):
    """An integer in ``[minimum, maximum]``.

    Parameters
    ----------
    minimum : int
        Smallest valid value.
    maximum : int, optional
        Largest valid value; default ``machine_limit(item_bytes)``.
    item_bytes : int
        Memory one unit needs [bytes] (a roll-out's states, a step's matrices), for the
        default maximum.
    """

    minimum: int = 1
    maximum: int | None = None
    item_bytes: int = 1024

    @property
    def upper(self) -> int:
        """The largest valid value."""
        return machine_limit(self.item_bytes) if self.maximum is None else self.maximum

    def describe(self) -> str:
        """``"an integer in [MIN, MAX]"``."""
        return f"an integer in [{self.minimum}, {self.upper}]"

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is an int within the bounds."""
        if isinstance(value, bool) or not isinstance(value, int):
            return ""
        return None if self.minimum <= value <= self.upper else ""


@dataclass(frozen=True)
class Number(Spec):
    """A finite number in ``[minimum, maximum]``; ``positive`` excludes zero and below."""

    minimum: float = -math.inf
    maximum: float = math.inf
    positive: bool = False

    def describe(self) -> str:
        """``"a positive number <= MAX"`` or ``"a number in [MIN, MAX]"``."""
        if self.positive:
            return "a positive number" + ("" if self.maximum == math.inf else
                                          f" <= {self.maximum:g}")
        if self.minimum == -math.inf and self.maximum == math.inf:
            return "a finite number"
        return f"a number in [{self.minimum:g}, {self.maximum:g}]"

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is a finite number within the bounds."""
        if not _number(value) or not math.isfinite(value):
            return ""
        if self.positive and value <= 0:
            return ""
        return None if self.minimum <= value <= self.maximum else ""


@dataclass(frozen=True)
class Flag(Spec):
    """``true`` or ``false``."""

    def describe(self) -> str:
        """``"true or false"``."""
        return "true or false"

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is a bool."""
        return None if isinstance(value, bool) else ""


@dataclass(frozen=True)
class Choice(Spec):
    """One of the strings ``options``.

    With ``kind`` (e.g. ``"push model"``) an unknown string at the top level of a budget key
    raises :class:`~ocskills.core.exceptions.UnknownNameError` (``unknown push model 'x';
    valid push model names: ...``).
    """

    options: tuple[str, ...]
    kind: str = ""

    def check(self, name: str, value: object) -> None:
        """As :meth:`Spec.check`; an unknown string is an ``UnknownNameError`` if ``kind``."""
        if self.kind and isinstance(value, str) and value not in self.options:
            raise UnknownNameError(self.kind, str(value), self.options)
        super().check(name, value)

    def describe(self) -> str:
        """``"one of 'a', 'b'"``."""
        return "one of " + ", ".join(repr(o) for o in self.options)

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is one of the options."""
        return None if isinstance(value, str) and value in self.options else ""


@dataclass(frozen=True)
class Nullable(Spec):
    """``null`` or a value of ``inner``."""

    inner: Spec

    def describe(self) -> str:
        """``"null or ..."``."""
        return f"null or {self.inner.describe()}"

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is ``None`` or fits ``inner``."""
        return None if value is None else self.inner.valid(value)


@dataclass(frozen=True)
class ListOf(Spec):
    """A list of ``min_len`` to ``max_len`` items, each fitting ``item``."""

    item: Spec
    min_len: int = 0
    max_len: int = 1000

    def describe(self) -> str:
        """``"a list of N..M items, each ..."``."""
        return f"a list of {self.min_len}..{self.max_len} items, each {self.item.describe()}"

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is a list of fitting items and length."""
        if not isinstance(value, list) or not self.min_len <= len(value) <= self.max_len:
            return ""
        for i, item in enumerate(value):
            reason = self.item.valid(item)
            if reason is not None:
                return f"item {i}: {item!r}{': ' + reason if reason else ''}"
        return None


@dataclass(frozen=True)
class Record(Spec):
    """A dict with exactly the keys of ``fields``, each value fitting its spec."""

    fields: Mapping[str, Spec] = field(default_factory=dict)

    def describe(self) -> str:
        """``"a dict {a: ..., b: ...}"``."""
        inner = ", ".join(f"{k!r}: {s.describe()}" for k, s in self.fields.items())
        return f"a dict {{{inner}}}"

    def valid(self, value: object) -> str | None:
        """Whether ``value`` is a dict with exactly these keys and fitting values."""
        if not isinstance(value, dict):
            return ""
        missing = [k for k in self.fields if k not in value]
        extra = [k for k in value if k not in self.fields]
        if missing or extra:
            return "; ".join([*([f"missing keys {missing}"] if missing else []),
                              *([f"unknown keys {extra}"] if extra else [])])
        for key, spec in self.fields.items():
            reason = spec.valid(value[key])
            if reason is not None:
                return f"{key!r}: {value[key]!r}{': ' + reason if reason else ''}"
        return None


#: A budget schema: budget key -> what it may hold.
Schema = Mapping[str, Spec]


def check_schema(schema: Schema, config: Mapping[str, Any], where: str = "") -> None:
    """Check every key of ``config`` that ``schema`` names.

    Parameters
    ----------
    schema : mapping
        Budget key -> :class:`Spec`.
    config : mapping
        Budget sizes (with overrides); keys the schema does not name are not checked here.
    where : str
        Added as a note to the error, e.g. ``"experiment 'x', budget 'smoke'"``.

    Raises
    ------
    ConfigError
        For the first value that does not fit its spec.
    """
    for key, spec in schema.items():
        if key in config:
            try:
                spec.check(key, config[key])
            except ConfigError as exc:
                if where:
                    exc.add_note(f"in {where}")
                raise


def check_at_most(config: Mapping[str, Any], key: str, limit_key: str) -> None:
    """Refuse ``config[key] > config[limit_key]`` (both counts; absent keys are not checked).

    Raises
    ------
    ConfigError
        Naming both keys and values, e.g. ``n_plot (60) must not exceed n_eval (50)``.
    """
    value: Any = config.get(key)
    limit: Any = config.get(limit_key)
    if _number(value) and _number(limit) and value > limit:
        raise ConfigError(f"{key} ({value}) must not exceed {limit_key} ({limit})")
