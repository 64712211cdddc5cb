"""An exclusive lock on a run or sweep folder, so that two vrheo processes
never write the same folder at once.

The lock is an advisory ``flock`` on ``FOLDER/.vrheo.lock``, held for as long
as the process works in the folder and released when it ends (also when it
is killed: the kernel drops the lock with the process). The file keeps the
holder's pid, for the message of a refused process. On platforms without
``fcntl`` no lock is taken.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import VrheoError

LOCK_NAME = ".vrheo.lock"

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - e.g. Windows
    fcntl = None  # type: ignore[assignment]


class FolderInUse(VrheoError):
    """Another process holds the folder's lock."""


class FolderLock:
    """``with FolderLock(folder): ...`` holds ``folder``'s lock (creating the
    folder); a second holder is refused with :class:`FolderInUse`."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        """Take the lock now or raise :class:`FolderInUse`."""
        if fcntl is None or self._fd is not None:
            return self
        self.folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise FolderInUse(
                f"{self.folder} is in use by another vrheo process (pid {holder}); "
                "wait for it to finish or stop it first"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock (the file stays)."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
