"""The dependency-aware numba disk cache: an edit of a helper file invalidates its callers."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ocskills.control.aico.riccati_kernel import backward_kernel as aico_backward
from ocskills.control.ilqg.recursion_kernel import backward_kernel as ilqg_backward
from ocskills.core import numba_cache

HELPER = """\
from {module} import njit


@njit(cache=True)
def helper(x):
    return x + {offset}
"""

CALLER = """\
from {module} import njit

from pkg_nc import helper as helpers


@njit(cache=True)
def _inner(x):
    return helpers.helper(x)


@njit(cache=True)
def caller(x):
    return 2.0 * _inner(x)
"""


def _write_package(root: Path, module: str, offset: float) -> None:
    pkg = root / "pkg_nc"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text(HELPER.format(module=module, offset=offset))
    (pkg / "caller.py").write_text(CALLER.format(module=module))


def _run_caller(root: Path) -> float:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")])
    env.pop("NUMBA_CACHE_DIR", None)
    env["NUMBA_DISABLE_JIT"] = "0"
    out = subprocess.run([sys.executable, "-c",
                          "from pkg_nc.caller import caller; print(repr(caller(1.0)))"],
                         env=env, check=True, capture_output=True, text=True, cwd=root)
    return float(out.stdout.strip())


def _cache_files(root: Path) -> list[str]:
    return sorted(p.name for p in (root / "pkg_nc" / "__pycache__").glob("caller.*.nbi"))


@pytest.mark.parametrize("module, stale", [("ocskills.core.numba_cache", False),
                                           ("numba", True)])
def test_an_edited_helper_invalidates_its_callers(tmp_path: Path, module: str,
                                                  stale: bool) -> None:
    """2 * (1 + offset): after the helper's edit the cached caller must use the new helper.

    With numba's own ``njit(cache=True)`` the caller keeps the old helper (the trap this
    module fixes; if a numba release fixes it, this case fails and tells). Exact floats.
    """
    _write_package(tmp_path, module, 1.0)
    assert _run_caller(tmp_path) == 4.0
    assert _cache_files(tmp_path), "the caller was not cached on disk"
    assert _run_caller(tmp_path) == 4.0  # loaded from the cache
    _write_package(tmp_path, module, 2.0)  # only helper.py changes
    assert _run_caller(tmp_path) == (4.0 if stale else 6.0)


def test_dependency_files_are_the_helpers_called_transitively() -> None:
    """The planners' kernels depend on the small-matrix and box-QP helper files."""
    ilqg = sorted(Path(p).name for p in numba_cache.dependency_files(ilqg_backward.py_func))
    assert ilqg == ["box_qp_kernel.py", "dense_kernels.py"]
    aico = [Path(p).name for p in numba_cache.dependency_files(aico_backward.py_func)]
    assert aico == ["dense_kernels.py"]


def test_njit_without_cache_keeps_numbas_null_cache() -> None:
    """``cache`` defaults to off, as in numba: nothing is written for such a kernel."""
    def twice(x: float) -> float:
        return 2.0 * x

    disp = numba_cache.njit(nogil=True)(twice)
    assert disp(1.5) == 3.0
    assert not isinstance(disp._cache, numba_cache.DependencyAwareCache)  # type: ignore[attr-defined]


def test_every_cached_kernel_uses_the_dependency_aware_njit() -> None:
    # a kernel decorated with numba's own njit(cache=True) would bring the stale-helper trap
    # back: no module of the package may take njit (or jit) from numba directly
    import ast
    from pathlib import Path

    import ocskills

    root = Path(ocskills.__file__).parent
    offenders = []
    for path in root.rglob("*.py"):
        if path.name == "numba_cache.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "numba" and any(
                    a.name in {"njit", "jit"} for a in node.names):
                offenders.append(str(path.relative_to(root)))
            if isinstance(node, ast.Attribute) and node.attr in {"njit", "jit"} and isinstance(
                    node.value, ast.Name) and node.value.id == "numba":
                offenders.append(str(path.relative_to(root)))
    assert offenders == []
