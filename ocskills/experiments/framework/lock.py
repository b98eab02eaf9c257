"""An exclusive lock on an experiment folder, held for the whole run.

The lock is ``fcntl.flock(LOCK_EX | LOCK_NB)`` on the file ``OUT/NAME/.lock``, which holds the
holder's process id. The kernel releases a ``flock`` when its process dies, however it dies, so a
lock file left by a killed run is stale by construction and the next run simply takes it. The
file is removed on release; since another process may have opened the old file just before, a
process that obtains the lock checks that the path still names the file it locked and retries
otherwise.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path
from types import TracebackType

from ocskills.core.exceptions import FolderLockedError, OutputError

LOCK_NAME = ".lock"


def _holder(fd: int) -> int | None:
    """The process id written into the lock file open as ``fd``, ``None`` if unreadable."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


class FolderLock:
    """Exclusive, non-blocking lock on ``folder`` (a context manager).

    Parameters
    ----------
    folder : path
        An existing folder; the lock file ``folder/.lock`` is created in it.

    Raises
    ------
    FolderLockedError
        On :meth:`acquire`, if another live process holds the lock (names its PID).
    OutputError
        If the lock file cannot be created or the file system does not support locks.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.path = Path(folder) / LOCK_NAME
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> None:
        """Take the lock at once or raise :class:`FolderLockedError`."""
        while self._fd is None:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise OutputError(
                    f"cannot create the lock file {str(self.path)!r}: {exc.strerror or exc}"
                ) from exc
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _holder(fd)
                os.close(fd)
                raise FolderLockedError(str(self.path.parent), pid) from None
            except OSError as exc:  # e.g. ENOLCK on a file system without locks
                os.close(fd)
                raise OutputError(
                    f"cannot lock {str(self.path)!r}: {exc.strerror or exc}; choose an --out on "
                    "a local file system"
                ) from exc
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the holder removed the file between our open and flock: retry
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            self._fd = fd

    def release(self) -> None:
        """Remove the lock file and release the lock (no-op if not held)."""
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        os.close(self._fd)  # closing the descriptor releases the flock
        self._fd = None

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()
