"""numba's ``njit`` with an on-disk cache that is invalidated by the kernels' helpers too.

numba's own cache (``njit(cache=True)``) keys a compiled kernel on the source of the file that
defines it. A kernel that calls a compiled helper of another file (the box QP or the small
factorizations of ``control/dense_kernels.py``) has the helper's code compiled into it, so an
edit of the helper alone leaves the caller's cached machine code stale: it would keep running
the old helper.

:func:`njit` here takes numba's options; with ``cache=True`` the index of each kernel is stamped
with the content hashes of its own file *and* of every file whose compiled functions it calls,
directly or through other compiled functions (found in the kernel's global names, including
module attributes such as ``dense_kernels.matmul``). A change of any of them makes the index
stale, and numba recompiles the kernel on its next call. The cache lives where numba puts it
(``__pycache__`` beside the module, or ``NUMBA_CACHE_DIR``).
"""

from __future__ import annotations

import hashlib
import inspect
import types
from collections.abc import Callable, Iterator
from typing import Any

import numba
from numba.core import caching
from numba.core.dispatcher import Dispatcher


def _called_dispatchers(code: types.CodeType, scope: dict[str, Any]) -> Iterator[Dispatcher]:
    """The compiled functions named in ``code`` (and its nested code), looked up in ``scope``."""
    names = set(code.co_names)
    for name in names:
        obj = scope.get(name)
        if isinstance(obj, Dispatcher):
            yield obj
        elif isinstance(obj, types.ModuleType):
            for attr in names:
                sub = getattr(obj, attr, None)
                if isinstance(sub, Dispatcher):
                    yield sub
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _called_dispatchers(const, scope)


def dependency_files(py_func: Callable[..., Any]) -> list[str]:
    """Source files of the compiled functions ``py_func`` calls, transitively (sorted).

    The file of ``py_func`` itself is not listed unless a helper in another file calls back
    into it.
    """
    own = inspect.getfile(py_func)
    files: set[str] = set()
    seen: set[int] = set()
    stack: list[Callable[..., Any]] = [py_func]
    while stack:
        func = stack.pop()
        for disp in _called_dispatchers(func.__code__, func.__globals__):
            if id(disp) in seen:
                continue
            seen.add(id(disp))
            files.add(inspect.getfile(disp.py_func))
            stack.append(disp.py_func)
    files.discard(own)
    return sorted(files)


def _file_hash(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


class _DependencyStampMixin:
    """A source-file locator whose stamp also holds the hashes of the helpers' files."""

    _py_func: Callable[..., Any]

    def get_source_stamp(self) -> Any:
        own = super().get_source_stamp()  # type: ignore[misc]
        deps = tuple((path, _file_hash(path)) for path in dependency_files(self._py_func))
        return own, deps

    @classmethod
    def from_function(cls, py_func: Callable[..., Any], py_file: str) -> Any:
        self = super().from_function(py_func, py_file)  # type: ignore[misc]
        if self is not None:
            self._py_func = py_func
        return self


class _UserProvided(_DependencyStampMixin, caching.UserProvidedCacheLocator):
    pass


class _InTree(_DependencyStampMixin, caching.InTreeCacheLocator):
    pass


class _UserWide(_DependencyStampMixin, caching.UserWideCacheLocator):
    pass


class _DependencyAwareImpl(caching.CompileResultCacheImpl):
    # numba's order: NUMBA_CACHE_DIR, then __pycache__ beside the module, then the user's cache
    _locator_classes = [_UserProvided, _InTree, _UserWide]


class DependencyAwareCache(caching.FunctionCache):
    """numba's function cache with the stamp of :class:`_DependencyStampMixin`."""

    _impl_class = _DependencyAwareImpl


def njit(**options: Any) -> Callable[[Callable[..., Any]], Dispatcher]:
    """``numba.njit(**options)``; with ``cache=True`` the dependency-aware disk cache.

    Used as ``@njit(cache=True, nogil=True)`` on a kernel defined in a module file.
    """
    cache = bool(options.pop("cache", False))

    def decorate(func: Callable[..., Any]) -> Dispatcher:
        disp = numba.njit(**options)(func)
        if cache:
            # what Dispatcher.enable_caching does, with the dependency-aware cache
            disp._cache = DependencyAwareCache(disp.py_func)
        return disp

    return decorate
