"""One registry mechanism: named entries of one kind, with provider modules imported on demand.

The robot catalogue (:mod:`ocskills.robots.catalog`), the task table
(:mod:`ocskills.tasks.registry`) and the experiment registry
(:mod:`ocskills.experiments.framework.registry`) are each a :class:`Registry`: a mapping from
a name to an entry (a spec factory, a task constructor, an :class:`Experiment`), with one error
for an unknown name and one rule for names taken twice. Entries that live in modules which
are expensive to import are registered by those modules themselves; the registry imports
its ``providers`` the first time it is queried.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from typing import Generic, TypeVar

from ocskills.core.exceptions import ConfigError, UnknownNameError

T = TypeVar("T")

__all__ = ["Registry"]


class Registry(Generic[T]):
    """Named entries of one kind.

    Parameters
    ----------
    kind : str
        What the entries are, for messages (``"robot"``, ``"task"``, ``"experiment"``).
    providers : tuple of str
        Modules that register entries when imported; imported once, on the first query.
    sort : bool
        Report :meth:`names` sorted (else in registration order).
    """

    def __init__(self, kind: str, providers: tuple[str, ...] = (), *, sort: bool = True) -> None:
        self.kind = kind
        self.providers = tuple(providers)
        self._sort = sort
        self._entries: dict[str, T] = {}
        self._loaded = not self.providers

    def _load(self) -> None:
        """Import the provider modules once (they call :meth:`add`)."""
        if self._loaded:
            return
        self._loaded = True  # set first: a provider may query the registry while importing
        try:
            for module in self.providers:
                importlib.import_module(module)
        except BaseException:
            self._loaded = False
            raise

    def add(self, name: str, entry: T, *, replace: bool = False) -> T:
        """Register ``entry`` under ``name`` and return it.

        Raises
        ------
        ConfigError
            If ``name`` is not a non-empty string, or is taken by another entry and
            ``replace`` is false.
        """
        if not isinstance(name, str) or not name:
            raise ConfigError(f"a {self.kind} name must be a non-empty string, got {name!r}")
        held = self._entries.get(name)
        if held is not None and held is not entry and not replace:
            raise ConfigError(
                f"a {self.kind} named {name!r} is already registered; choose another name"
            )
        self._entries[name] = entry
        return entry

    def remove(self, name: str) -> None:
        """Forget ``name`` (no error if absent)."""
        self._entries.pop(name, None)

    def get(self, name: str) -> T:
        """The entry registered as ``name``.

        Raises
        ------
        UnknownNameError
            If no entry has that name; the message lists the valid names.
        """
        if name not in self._entries:  # entries added by hand need no provider import
            self._load()
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise UnknownNameError(self.kind, str(name), self._entries) from None

    def names(self) -> tuple[str, ...]:
        """The registered names (sorted, or in registration order)."""
        self._load()
        return tuple(sorted(self._entries)) if self._sort else tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())
