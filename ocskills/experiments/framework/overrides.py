"""Budget overrides: ``--set KEY=VALUE`` parsed, checked against the budget and applied.

A budget's sizes (:attr:`Experiment.budgets`) are plain JSON values. An override replaces one of
them for a run. It must name a key the budget holds and keep the JSON type of the budget's value:

=================  ==========================================================
budget value       accepted override
=================  ==========================================================
bool               bool (``true`` / ``false``)
int                int
float              int or float (an int is stored as a float)
str                str
list               list; if the budget's list holds numbers (or strings, or
                   bools) only, so must the override (ints allowed for floats)
dict               dict
``None``           any JSON value
=================  ==========================================================

Numbers must be finite, values nest at most :data:`MAX_DEPTH` lists/dicts deep. On the command
line VALUE is read as JSON (``10``, ``0.01``, ``true``,
``[10, 15]``, ``{"a": 1}``, ``"text"``); text that is not valid JSON is taken as a plain string
(``push_model=shoulder``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.io import plain_json

#: How deeply lists and dicts may nest in an override value.
MAX_DEPTH = 8


def parse_value(text: str) -> object:
    """The JSON value of ``text``, or ``text`` itself if it is not valid JSON.

    ``NaN`` and ``Infinity`` (which Python's JSON reader accepts) stay numbers here and are
    refused by :func:`apply_overrides`.

    Raises
    ------
    ConfigError
        For JSON nested too deeply for Python's reader (far beyond :data:`MAX_DEPTH`, which
        :func:`apply_overrides` enforces).
    """
    try:
        return json.loads(text)
    except RecursionError:
        raise ConfigError(
            f"--set value {text[:40]!r}... nests lists/dicts more than {MAX_DEPTH} deep"
        ) from None
    except ValueError:
        return text


def value_depth(value: object) -> int:
    """How deeply lists/tuples/dicts nest in ``value`` (0 for a scalar), without recursion."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, Mapping):
            children: Iterable[Any] = item.values()
        elif isinstance(item, list | tuple):
            children = item
        else:
            continue
        deepest = max(deepest, depth + 1)
        if deepest > MAX_DEPTH:
            return deepest
        stack.extend((child, depth + 1) for child in children)
    return deepest


def parse_assignments(items: Iterable[str]) -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` as ``{KEY: value}`` (values by :func:`parse_value`).

    The key is the text before the first ``=`` (surrounding blanks removed); the value is
    everything after it.

    Raises
    ------
    ConfigError
        For an item without ``=``, with an empty key, or a key given twice.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(
                f"--set expects KEY=VALUE (e.g. --set samples=300), got {str(item)!r}"
            )
        if key in out:
            raise ConfigError(f"--set {key}=... is given more than once; give each key once")
        out[key] = parse_value(text)
    return out


def _kind(value: object) -> str:
    """JSON type name of ``value``: bool, int, float, str, list, dict or null."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "bool"
    for kind, types in (("int", int), ("float", float), ("str", str), ("list", list),
                        ("dict", dict)):
        if isinstance(value, types):
            return kind
    return type(value).__name__


_EXPECTED = {
    "bool": ("a bool (true or false)", "bools"),
    "int": ("an integer", "integers"),
    "float": ("a number", "numbers"),
    "str": ("a string", "strings"),
    "list": ("a list", "lists"),
    "dict": ("a dict (JSON object)", "dicts"),
}


def _fit(value: Any, default: Any) -> tuple[Any, str | None]:
    """``(value converted to the kind of default, None)`` or ``(value, what was expected)``."""
    want, got = _kind(default), _kind(value)
    if want == "null":
        return value, None
    if want == "float" and got == "int":
        return float(value), None
    if want != got:
        return value, _EXPECTED.get(want, (want, want))[0]
    if want == "list" and default:
        kinds = {_kind(v) for v in default}
        if kinds == {"int", "float"}:
            kinds = {"float"}
        if len(kinds) == 1 and "null" not in kinds:
            item = 1.0 if kinds == {"float"} else default[0]
            fitted = [_fit(v, item) for v in value]
            if any(e is not None for _, e in fitted):
                return value, f"a list of {_EXPECTED[kinds.pop()][1]}"
            return [v for v, _ in fitted], None
    return value, None


def _non_finite(value: object) -> bool:
    """Whether ``value`` is or holds a NaN or infinite float."""
    if isinstance(value, float):
        return not math.isfinite(value)
    if isinstance(value, list):
        return any(_non_finite(v) for v in value)
    if isinstance(value, dict):
        return any(_non_finite(v) for v in value.values())
    return False


def apply_overrides(
    sizes: Mapping[str, Any], overrides: Mapping[str, Any], where: str
) -> dict[str, Any]:
    """Check ``overrides`` against the budget ``sizes``; return them converted.

    Parameters
    ----------
    sizes : mapping
        The budget's sizes (its keys are the valid override keys).
    overrides : mapping
        Key -> new value (JSON-able: numbers, strings, bools, lists, dicts, ``None``; numpy
        scalars and arrays, tuples are converted).
    where : str
        ``"experiment 'x', budget 'smoke'"``, used in the error messages.

    Returns
    -------
    dict
        Key -> value as it enters the run configuration (ints become floats where the budget
        holds a float); apply it with ``{**sizes, **result}``.

    Raises
    ------
    UnknownNameError
        For a key the budget does not hold; the message lists the valid keys.
    ConfigError
        For ``overrides`` that is not a mapping, a value whose type does not fit the budget's
        value, a non-finite number, a value nested deeper than :data:`MAX_DEPTH` or a value
        that is not JSON-able.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError(
            f"overrides must be a mapping key -> value, got {overrides!r}; for "
            "['KEY=VALUE', ...] use ocskills.experiments.framework.overrides.parse_assignments"
        )
    out: dict[str, Any] = {}
    for key, raw in overrides.items():
        if key not in sizes:
            unknown = UnknownNameError("config key", str(key), [str(k) for k in sizes])
            hint = {"budget": " (choose the budget with --budget)",
                    "seed": " (choose the seed with --seed)"}.get(str(key), "")
            unknown.add_note(f"{where} has these keys; see `ocskills list`{hint}")
            raise unknown
        if value_depth(raw) > MAX_DEPTH:
            raise ConfigError(
                f"{where}: config key {key!r} nests lists/dicts more than {MAX_DEPTH} deep"
            )
        value = plain_json(raw, encode_special=False)
        try:
            json.dumps(value, allow_nan=False)
        except (TypeError, ValueError) as exc:
            what = "must be finite" if _non_finite(value) else "must be JSON-able"
            raise ConfigError(f"{where}: config key {key!r} {what}, got {raw!r}") from exc
        default = plain_json(sizes[key], encode_special=False)
        fitted, expected = _fit(value, default)
        if expected is not None:
            raise ConfigError(
                f"{where}: config key {key!r} expects {expected} like the budget's "
                f"{json.dumps(default, default=repr)}, got {raw!r} ({_kind(value)})"
            )
        out[str(key)] = fitted
    return out


def format_assignments(overrides: Mapping[str, Any]) -> list[str]:
    """Overrides as the ``--set`` arguments that reproduce them.

    ``{"a": [1, 2], "b": "x"}`` gives ``["a=[1,2]", "b=x"]``; strings are written plain unless
    they would read back as JSON.
    """
    out = []
    for key, value in overrides.items():
        text = value if isinstance(value, str) and _reads_as_text(value) else json.dumps(
            value, separators=(",", ":"))
        out.append(f"{key}={text}")
    return out


def _reads_as_text(text: str) -> bool:
    """Whether :func:`parse_value` gives ``text`` back unchanged as a string."""
    try:
        json.loads(text)
    except ValueError:
        return True
    return False
