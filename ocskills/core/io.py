"""Atomic result files: a reader never sees a half-written file."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import OutputError


def ensure_dir(path: str | os.PathLike[str]) -> Path:
    """Create ``path`` (and parents) and check that it is a writable folder.

    Raises
    ------
    OutputError
        If the folder cannot be created or written to.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"output path {str(p)!r} exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {str(p)!r}: {exc.strerror or exc}") from exc
    if not os.access(p, os.W_OK | os.X_OK):
        raise OutputError(f"output folder {str(p)!r} is not writable; choose another with --out")
    return p


def temp_prefix(name: str) -> str:
    """Prefix ``.NAME.PID.`` of the temporary files this process writes for ``name``."""
    return f".{name}.{os.getpid()}."


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename.

    The temporary file, ``.NAME.PID.XXXXXXXX.tmp`` beside ``path``, carries this process' id
    (:func:`temp_prefix`), so a process cleaning up after a killed writer can tell its own
    files from another's.
    """
    target = Path(path)
    folder = ensure_dir(target.parent)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(target.name), suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc
    return target


def plain_json(obj: object, encode_special: bool = True) -> object:
    """``obj`` with numpy values, tuples and mappings as plain Python JSON types.

    With ``encode_special`` NaN becomes ``None``, infinities ``"inf"``/``"-inf"`` and paths
    strings (what the result files store); without, those values are left as they are (so a
    caller can still tell them apart, e.g. to refuse them).
    """
    if isinstance(obj, Mapping):
        return {str(k): plain_json(v, encode_special) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain_json(v, encode_special) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain_json(obj.tolist(), encode_special)
    if isinstance(obj, np.generic):
        return plain_json(obj.item(), encode_special)
    if encode_special and isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if encode_special and isinstance(obj, Path):
        return str(obj)
    return obj


def atomic_write_json(path: str | os.PathLike[str], obj: object) -> Path:
    """Write ``obj`` as indented JSON atomically (numpy values converted, NaN as null)."""
    text = json.dumps(plain_json(obj), indent=2, sort_keys=False, allow_nan=False)
    return atomic_write_bytes(path, (text + "\n").encode())


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file written by :func:`atomic_write_json`."""
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def atomic_write_npz(path: str | os.PathLike[str], **arrays: ArrayLike) -> Path:
    """Write arrays to a compressed ``.npz`` file atomically."""
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, allow_pickle=False, **{k: np.asarray(v) for k, v in arrays.items()})
    return atomic_write_bytes(path, buf.getvalue())
