"""An exclusive lock file beside the database: one daemon per queue."""

from __future__ import annotations

import fcntl
import os
from typing import TYPE_CHECKING

from fleetd.store.errors import StoreLockedError

if TYPE_CHECKING:
    from pathlib import Path


class DatabaseLock:
    """Hold ``<database>.lock`` with ``flock`` for as long as the queue is open.

    The kernel drops the lock when the holder exits, however it exits (SIGKILL included), so a
    crashed daemon never leaves a stale lock. The file keeps the holder's pid for the message.

    Parameters
    ----------
    database : Path
        The database file the lock guards.
    """

    def __init__(self, database: Path) -> None:
        self.database = database
        self.path = database.with_name(database.name + ".lock")
        self._fd: int | None = None

    def acquire(self) -> None:
        """Take the lock, or raise :class:`StoreLockedError` naming the holder's pid."""
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise StoreLockedError(
                self.database,
                f"another fleetd process (pid {holder}) is using this task database; stop it "
                "or give this one another state directory",
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._fd = fd

    def release(self) -> None:
        """Drop the lock (the file stays; an unlocked file means nobody holds it)."""
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
