"""Why the ticket queue refuses to open a database; the file is never changed or deleted."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path


class StoreError(RuntimeError):
    """The queue database cannot be used; ``path`` names the file."""

    def __init__(self, path: Path, message: str) -> None:
        super().__init__(f"{path}: {message}")
        self.path = path
        self.message = message


class StoreLockedError(StoreError):
    """Another fleetd process holds the database."""


class StoreCorruptError(StoreError):
    """The file is not a readable SQLite database, or not one of fleetd's."""


class StoreVersionError(StoreError):
    """The database was written by a newer fleetd (its schema version is higher)."""
