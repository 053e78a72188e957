"""The ticket queue's tables and the migrations that build them, one schema version each.

The design report's three tables keep its columns (``AvailableBots``, ``Pending``,
``Completed``); what a real queue needs beyond them is added:

- ``Active``: tasks a robot holds, with the robot, start time, its initial pose and attempts.
- ``Completed`` gains the terminal ``status`` (succeeded / failed / canceled), the Nav2-style
  ``error_code`` and ``message``, and what the drive cost (distance, recoveries).
- ``Withdrawn``: tasks that ended without a robot (canceled while pending, or failed because no
  robot could reach them); ``Completed``'s columns ``bot`` and ``bot_initial_pose`` are
  NOT NULL, and a task that never had a robot has neither.
- ``priority``, ``attempts`` and a client idempotency key on every task; ``TaskKeys`` makes a key
  unique across all the tables, whichever one holds its task (the ``PendingKey`` trigger fills it
  when a keyed task is first queued).

A task moves between tables by a DELETE and an INSERT with the same id in one transaction, so it
is always in exactly one of them. ``Pending.id`` is AUTOINCREMENT: an id is never handed out twice,
even after its task moved on.
"""

from __future__ import annotations

APPLICATION_ID = 0x666C7464
"""``PRAGMA application_id`` of a fleetd queue database ("fltd")."""

MIGRATIONS: tuple[tuple[str, ...], ...] = (
    # version 1
    (
        """CREATE TABLE AvailableBots (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            namespace TEXT NOT NULL UNIQUE
        )""",
        """CREATE TABLE Pending (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            x_coordinate FLOAT NOT NULL,
            y_coordinate FLOAT NOT NULL,
            timestamp_added TIMESTAMP NOT NULL,
            priority INTEGER NOT NULL DEFAULT 0,
            client_key TEXT,
            attempts INTEGER NOT NULL DEFAULT 0,
            message TEXT NOT NULL DEFAULT ''
        )""",
        "CREATE INDEX PendingOrder ON Pending (priority DESC, id)",
        """CREATE TABLE Active (
            id INTEGER PRIMARY KEY,
            x_coordinate FLOAT NOT NULL,
            y_coordinate FLOAT NOT NULL,
            bot TEXT NOT NULL UNIQUE,
            timestamp_added TIMESTAMP NOT NULL,
            timestamp_started TIMESTAMP NOT NULL,
            bot_initial_pose TEXT NOT NULL,
            priority INTEGER NOT NULL,
            client_key TEXT,
            attempts INTEGER NOT NULL
        )""",
        """CREATE TABLE Completed (
            id INTEGER PRIMARY KEY,
            x_coordinate FLOAT NOT NULL,
            y_coordinate FLOAT NOT NULL,
            bot TEXT NOT NULL,
            timestamp_completed TIMESTAMP NOT NULL,
            timestamp_added TIMESTAMP NOT NULL,
            timestamp_started TIMESTAMP NOT NULL,
            bot_initial_pose TEXT NOT NULL,
            status TEXT NOT NULL CHECK (status IN ('succeeded', 'failed', 'canceled')),
            error_code INTEGER NOT NULL DEFAULT 0,
            message TEXT NOT NULL DEFAULT '',
            priority INTEGER NOT NULL,
            client_key TEXT,
            attempts INTEGER NOT NULL,
            distance_m FLOAT NOT NULL DEFAULT 0,
            recoveries INTEGER NOT NULL DEFAULT 0
        )""",
        """CREATE TABLE Withdrawn (
            id INTEGER PRIMARY KEY,
            x_coordinate FLOAT NOT NULL,
            y_coordinate FLOAT NOT NULL,
            timestamp_added TIMESTAMP NOT NULL,
            timestamp_closed TIMESTAMP NOT NULL,
            status TEXT NOT NULL CHECK (status IN ('failed', 'canceled')),
            error_code INTEGER NOT NULL DEFAULT 0,
            message TEXT NOT NULL DEFAULT '',
            priority INTEGER NOT NULL,
            client_key TEXT,
            attempts INTEGER NOT NULL
        )""",
        """CREATE TABLE TaskKeys (
            client_key TEXT PRIMARY KEY,
            id INTEGER NOT NULL UNIQUE
        )""",
        # a keyed task's key is recorded in the statement that first queues it
        """CREATE TRIGGER PendingKey AFTER INSERT ON Pending WHEN NEW.client_key IS NOT NULL
        BEGIN
            INSERT OR IGNORE INTO TaskKeys (client_key, id) VALUES (NEW.client_key, NEW.id);
        END""",
        # every task in one shape, whichever table holds it (for queries by people and by code)
        """CREATE VIEW Tasks AS
            SELECT id, x_coordinate, y_coordinate, 'pending' AS status, priority, client_key,
                attempts, timestamp_added, NULL AS timestamp_started, NULL AS timestamp_finished,
                NULL AS bot, NULL AS bot_initial_pose, 0 AS error_code, message,
                0.0 AS distance_m, 0 AS recoveries
            FROM Pending
            UNION ALL
            SELECT id, x_coordinate, y_coordinate, 'active', priority, client_key, attempts,
                timestamp_added, timestamp_started, NULL, bot, bot_initial_pose, 0, '', 0.0, 0
            FROM Active
            UNION ALL
            SELECT id, x_coordinate, y_coordinate, status, priority, client_key, attempts,
                timestamp_added, timestamp_started, timestamp_completed, bot, bot_initial_pose,
                error_code, message, distance_m, recoveries
            FROM Completed
            UNION ALL
            SELECT id, x_coordinate, y_coordinate, status, priority, client_key, attempts,
                timestamp_added, NULL, timestamp_closed, NULL, NULL, error_code, message, 0.0, 0
            FROM Withdrawn""",
    ),
)
"""SQL statements per schema version; ``MIGRATIONS[n - 1]`` takes a database to version n."""

SCHEMA_VERSION = len(MIGRATIONS)
"""The version this code writes (``PRAGMA user_version``)."""
