"""Synergy tables cached on disk, so that experiments and tutorials do not rebuild them.

A cache file (``.npz``, written atomically) is keyed by a SHA-256 of everything the tables depend
on: the robot's URDF, ``q_init``, the backend, the grid and the tolerances. The folder is
``$OCSKILLS_CACHE/synergies`` (default ``~/.cache/ocskills/synergies``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from ocskills.core.io import atomic_write_npz
from ocskills.movement.synergies.kinematic.setup import SynergySetup
from ocskills.movement.synergies.kinematic.synergies import KinematicSynergies, build_synergies
from ocskills.movement.synergies.kinematic.table import SynergyTable

#: Bump when the construction changes, so that old files are not read.
CACHE_VERSION = 1
FIELDS = ("s", "offsets", "pcom", "residuals", "iterations")


def cache_dir() -> Path:
    """The folder of the cached tables (see the module docstring)."""
    root = os.environ.get("OCSKILLS_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "ocskills"
    return base / "synergies"


def cache_key(setup: SynergySetup, backend: str, intervals: int, tol: float, foot_tol: float,
              max_iter: int) -> str:
    """Hex SHA-256 of the inputs of the construction."""
    h = hashlib.sha256()
    h.update(setup.spec.to_urdf().encode())
    h.update(np.ascontiguousarray(setup.q_init).tobytes())
    h.update(repr((CACHE_VERSION, backend, intervals, tol, foot_tol, max_iter,
                   setup.left_foot, setup.right_foot, setup.upright)).encode())
    if not setup.double_support:  # single support: its own joints and polygon
        h.update(repr((setup.synergy_joints, setup.polygon.center.tolist(),
                       setup.polygon.half.tolist())).encode())
    return h.hexdigest()


def cached_synergies(
    setup: SynergySetup,
    backend: str = "placo",
    intervals: int = 80,
    *,
    tol: float = 1e-6,
    foot_tol: float = 1e-6,
    max_iter: int = 50,
    folder: Path | None = None,
) -> KinematicSynergies:
    """The synergies of ``setup``: read from the cache, or built and written there.

    Parameters are those of
    :func:`~ocskills.movement.synergies.kinematic.synergies.build_synergies`; ``folder``
    overrides :func:`cache_dir`.

    Raises
    ------
    OutputError
        If the cache file cannot be written.
    """
    key = cache_key(setup, backend, intervals, tol, foot_tol, max_iter)
    path = (folder or cache_dir()) / f"{setup.spec.name}-{backend}-{intervals}-{key[:16]}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) == key:
                tables = [SynergyTable(axis, *(np.array(data[f"{a}_{f}"]) for f in FIELDS))
                          for axis, a in enumerate("xy")]
                return KinematicSynergies(setup.q_init.copy(), tables[0], tables[1], backend)
    synergies = build_synergies(setup, backend, intervals, tol=tol, foot_tol=foot_tol,
                                max_iter=max_iter)
    arrays = {f"{a}_{f}": getattr(t, f) for a, t in (("x", synergies.x), ("y", synergies.y))
              for f in FIELDS}
    atomic_write_npz(path, key=np.array(key), **arrays)
    return synergies
