"""The durable task queue (aiosqlite): one database file, one writer connection."""

from __future__ import annotations

from fleetd.store.errors import StoreCorruptError, StoreError, StoreLockedError, StoreVersionError
from fleetd.store.queue import TaskStore, open_store

__all__ = [
    "StoreCorruptError",
    "StoreError",
    "StoreLockedError",
    "StoreVersionError",
    "TaskStore",
    "open_store",
]
