"""The daemon link's pure parts: reconnect backoff and notification -> message mapping."""

from __future__ import annotations

from fleetd.api.client import Notification
from tui.connection import FIRST_RETRY_S, MAX_RETRY_S, message_for, next_retry_s
from tui.messages import EventArrived, SnapshotArrived


def test_backoff_doubles_from_the_first_retry_and_never_exceeds_two_seconds():
    waits = [next_retry_s(None)]
    for _ in range(10):
        waits.append(next_retry_s(waits[-1]))
    assert waits[0] == FIRST_RETRY_S
    assert waits[1] == 2 * FIRST_RETRY_S
    assert max(waits) == MAX_RETRY_S <= 2.0
    assert waits == sorted(waits)


def test_notifications_become_app_messages_and_unknown_kinds_are_dropped():
    snapshot = message_for(Notification("snapshot", {"status": {"sim_time_s": 1.0}}))
    event = message_for(Notification("event", {"message": "hello"}))
    assert isinstance(snapshot, SnapshotArrived)
    assert snapshot.snapshot["status"]["sim_time_s"] == 1.0
    assert isinstance(event, EventArrived) and event.event["message"] == "hello"
    assert message_for(Notification("gossip", {})) is None


def test_a_newer_snapshot_replaces_a_queued_one_but_not_an_event():
    older = SnapshotArrived({"n": 1})
    assert older.can_replace(SnapshotArrived({"n": 2}))
    assert not older.can_replace(EventArrived({}))
