r"""A set of motion templates with its start template and successor relation ``A(sigma_k)``.

At the first decision only the start template (or one of several start templates) is allowed;
after template ``m_p`` the allowed set is ``successors[p]`` (Sec. 7.2). A template that ends
the episode has no successors.
Decision states are ``z = [s, u_t]`` (the observation and the last torque); a template uses
``z`` whole if it :attr:`~MotionTemplate.extends_state`, else only ``s``
(:meth:`TemplateSet.template_state`). Parameters of different sizes are stored padded with
zeros to ``k_max`` (:meth:`TemplateSet.pad`, :meth:`TemplateSet.unpad`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.movement.templates.template import MotionTemplate


@dataclass(frozen=True)
class TemplateSet:
    """Templates ``m_0 .. m_{P-1}``, the start index and the allowed successors.

    Parameters
    ----------
    templates : sequence of MotionTemplate
        The templates (distinct names).
    start : int or tuple of int
        Index of the template of the first decision, or the indices allowed there (Sec. 7.5.2:
        ``m0`` directly or ``m1`` first).
    successors : mapping int -> sequence of int
        Allowed next templates after each template (every index a key; empty exactly for the
        templates that end the episode).
    n_u : int
        Control dimension (the size of the state extension ``u_t``).

    Raises
    ------
    ConfigError
        Duplicate names, a bad start or successor index, a missing key, or successors of a
        template that ends the episode (or none of one that does not).
    """

    templates: tuple[MotionTemplate, ...]
    start: int | tuple[int, ...]
    successors: Mapping[int, tuple[int, ...]]
    n_u: int = 1
    #: Indices of the templates allowed at the first decision (from ``start``).
    starts: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        temps = tuple(self.templates)
        object.__setattr__(self, "templates", temps)
        names = [m.name for m in temps]
        if len(set(names)) != len(names):
            raise ConfigError(f"template names must be distinct, got {names}")
        n = len(temps)
        starts = (self.start,) if isinstance(self.start, int | np.integer) else tuple(self.start)
        if not starts or any(not 0 <= int(p) < n for p in starts):
            raise ConfigError(f"start index {self.start} outside 0 .. {n - 1}")
        object.__setattr__(self, "starts", tuple(int(p) for p in starts))
        if set(self.successors) != set(range(n)):
            raise ConfigError(
                f"successors need exactly the keys 0 .. {n - 1}, got {sorted(self.successors)}"
            )
        succ: dict[int, tuple[int, ...]] = {}
        for p, nxt in self.successors.items():
            following = tuple(int(q) for q in nxt)
            bad = [q for q in following if not 0 <= q < n]
            if bad:
                raise ConfigError(f"successors of {names[p]!r}: indices {bad} outside 0 .. {n - 1}")
            if temps[p].ends_episode != (not following):
                raise ConfigError(
                    f"template {names[p]!r}: only templates that end the episode have no "
                    f"successors (ends_episode={temps[p].ends_episode}, successors {following})"
                )
            succ[p] = following
        object.__setattr__(self, "successors", succ)
        if self.n_u < 1:
            raise ConfigError(f"n_u must be >= 1, got {self.n_u}")

    def __len__(self) -> int:
        return len(self.templates)

    @property
    def names(self) -> tuple[str, ...]:
        """Template names in index order."""
        return tuple(m.name for m in self.templates)

    @property
    def k_max(self) -> int:
        """Largest parameter dimension (width of the stored, padded parameters)."""
        return max(m.k for m in self.templates)

    def index(self, name: str) -> int:
        """Index of the template called ``name`` (raises :class:`UnknownNameError`)."""
        if name not in self.names:
            raise UnknownNameError("motion template", name, self.names)
        return self.names.index(name)

    def allowed(self, previous: int | None) -> tuple[int, ...]:
        """``A(sigma_k)``: the start templates first (``previous=None``), then the successors."""
        if previous is None:
            return self.starts
        self._check_index(previous)
        return self.successors[previous]

    def check_next(self, previous: int | None, chosen: int) -> int:
        """``chosen`` if allowed after ``previous``, else a :class:`ConfigError` naming the set."""
        self._check_index(chosen)
        ok = self.allowed(previous)
        if chosen not in ok:
            after = "at the start" if previous is None else f"after {self.names[previous]!r}"
            valid = ", ".join(self.names[q] for q in ok) or "none (the episode has ended)"
            raise ConfigError(
                f"template {self.names[chosen]!r} is not allowed {after}; allowed: {valid}"
            )
        return chosen

    def _check_index(self, p: int) -> None:
        if isinstance(p, bool) or not isinstance(p, int | np.integer) or not 0 <= p < len(self):
            raise ConfigError(f"template index {p!r} outside 0 .. {len(self) - 1}")

    def template_state(self, p: int, z: ArrayLike) -> FloatArray:
        """The state of template ``p`` from decision states ``z = [s, u_t]`` (..., n_s + n_u)."""
        self._check_index(p)
        arr = np.asarray(z, dtype=np.float64)
        return arr if self.templates[p].extends_state else arr[..., : arr.shape[-1] - self.n_u]

    def pad(self, p: int, w: ArrayLike) -> FloatArray:
        """Parameters ``w`` (k_p,) of template ``p`` padded with zeros to (k_max,)."""
        self._check_index(p)
        k = self.templates[p].k
        out = np.zeros(self.k_max)
        out[:k] = check_array(f"parameters of template {self.names[p]!r}", w, (k,))
        return out

    def unpad(self, p: int, stored: ArrayLike) -> FloatArray:
        """The first ``k_p`` entries of stored parameters (..., k_max)."""
        self._check_index(p)
        return np.asarray(stored, dtype=np.float64)[..., : self.templates[p].k]

