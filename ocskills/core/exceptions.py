"""The package's exception tree.

Every error raised on purpose by ``ocskills`` derives from :class:`OcskillsError`. Errors that
describe a bad argument also derive from the matching builtin (``ValueError``, ``LookupError``,
``OSError``, ``ImportError``, ``RuntimeError``), so callers may catch either. Backend failures
(CasADi, Pinocchio, MuJoCo, OSQP) are re-raised as one of these ``from`` the original exception.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any


class OcskillsError(Exception):
    """Base class of every error raised by ``ocskills``."""


class ShapeError(OcskillsError, ValueError):
    """An array has the wrong shape.

    Parameters
    ----------
    name : str
        Name of the offending argument.
    expected : tuple or None
        Expected shape; ``None`` entries match any size, ``None`` any shape (with ``received``).
    actual : tuple
        Shape that was received.
    received : str, optional
        What was received instead of an array (e.g. ``"str 'abc'"``): the value is not numeric.
    """

    def __init__(self, name: str, expected: Sequence[int | None] | None, actual: Sequence[int],
                 received: str = "") -> None:
        self.name = name
        self.expected = None if expected is None else tuple(expected)
        self.actual = tuple(actual)
        self.received = received
        sizes = ["any" if e is None else str(e) for e in self.expected or ()]
        exp = "(" + ", ".join(sizes) + ("," if len(sizes) == 1 else "") + ")"
        if received:
            shaped = "" if self.expected is None else f" with shape {exp}"
            message = f"{name} must be numeric{shaped}, got {received}"
        else:
            message = f"{name} must have shape {exp}, got shape {self.actual}"
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:  # picklable: crosses process-pool boundaries
        return (type(self), (self.name, self.expected, self.actual, self.received))


class NonFiniteError(OcskillsError, ValueError):
    """An array holds NaN or infinite entries where finite values are required."""

    def __init__(self, name: str, indices: Sequence[int] | None = None) -> None:
        self.name = name
        self.indices = None if indices is None else tuple(indices)
        where = "" if indices is None else f" at flat indices {list(self.indices or ())[:8]}"
        super().__init__(f"{name} must be finite (no NaN or inf), found non-finite entries{where}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.name, self.indices))


class NonFiniteCostError(NonFiniteError):
    """Costs told to a search are NaN or infinite.

    Parameters
    ----------
    values : mapping of int to float
        The offending candidates' indices and costs.
    """

    def __init__(self, values: Mapping[int, float]) -> None:
        self.values = dict(values)
        self.name = "costs"
        self.indices = tuple(self.values)
        kinds = ", ".join(f"costs[{i}] = {v}" for i, v in list(self.values.items())[:5])
        Exception.__init__(
            self,
            f"costs must be finite, one per candidate, got {kinds}; evaluate those candidates "
            "again or assign them a finite penalty cost",
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.values,))


class BoundsError(OcskillsError, ValueError):
    """Bounds are inconsistent (lower > upper) or a value lies outside its bounds."""


class ModelError(OcskillsError):
    """A robot model is missing, malformed or inconsistent."""


class ConfigError(OcskillsError, ValueError):
    """A configuration value (option, budget, executor, ...) is not valid."""


class UnknownNameError(ConfigError, LookupError):
    """A name (task, experiment, model, joint, ...) is not known.

    Parameters
    ----------
    kind : str
        What was looked up, e.g. ``"experiment"``.
    name : str
        The name that was asked for.
    valid : iterable of str
        The names that would have been valid.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(sorted(valid))
        super().__init__(f"unknown {kind} {name!r}; valid {kind} names: {', '.join(self.valid)}")

    def __str__(self) -> str:  # LookupError would quote the message otherwise
        return str(self.args[0])

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.kind, self.name, self.valid))


class SolverError(OcskillsError, RuntimeError):
    """A numerical solver (QP, planner, integrator) failed."""


class DivergenceError(SolverError):
    """A simulation or iteration produced non-finite or exploding values."""


class OutputError(OcskillsError, OSError):
    """An output location cannot be created or written."""


class MissingDependencyError(OcskillsError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    def __init__(self, package: str, extra: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{package} is required for this feature; install it with "
            f"`pip install 'ocskills[{extra}]'`"
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.package, self.extra))


class FolderLockedError(OutputError):
    """An output folder is locked by another running process.

    Parameters
    ----------
    path : str
        The locked folder.
    pid : int or None
        Process id of the holder, ``None`` if it could not be read.
    """

    def __init__(self, path: str, pid: int | None) -> None:
        self.path = path
        self.pid = pid
        holder = f"process {pid}" if pid is not None else "another process"
        super().__init__(
            f"output folder {path!r} is in use by {holder} (another run of the same "
            "experiment); wait for it to finish, stop it, or choose another --out"
        )

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.path, self.pid))


class RenderError(OcskillsError, RuntimeError):
    """MuJoCo's off-screen renderer is unavailable (no OpenGL context) or failed."""
