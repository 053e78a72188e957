"""Teleop: the keys' velocities, and one call at a time with the newest command winning."""

from __future__ import annotations

import asyncio

from fleetd.api.client import DaemonNotRunning, RemoteError
from tui.messages import CallDone
from tui.teleop import DEAD_MAN_TIMEOUT_S, DRIVE_KEYS, STOP, DriveCommand, teleop_params
from tui.teleop_sender import TeleopSender


def test_arrow_keys_drive_forward_and_turn_counter_clockwise_on_left():
    assert DRIVE_KEYS["up"] == DriveCommand(0.22, 0.0)
    assert DRIVE_KEYS["down"].linear_mps < 0
    assert DRIVE_KEYS["left"] == DriveCommand(0.0, 1.5)
    assert DRIVE_KEYS["right"].angular_radps == -1.5
    assert DriveCommand(0.0, 0.0) == STOP


def test_teleop_params_carry_the_dead_man_timeout():
    assert teleop_params("bot1", DRIVE_KEYS["up"]) == {
        "bot": "bot1",
        "linear": 0.22,
        "angular": 0.0,
        "timeout_s": DEAD_MAN_TIMEOUT_S,
    }
    assert 0.05 <= DEAD_MAN_TIMEOUT_S <= 5  # the range the daemon accepts


class _SlowDaemonCalls:
    """Records calls; each one waits until the test lets it answer."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, dict]] = []
        self.answer = asyncio.Event()
        self.refuse_with: Exception | None = None

    async def __call__(self, method: str, **params):
        self.calls.append((method, params))
        await self.answer.wait()
        self.answer.clear()
        if self.refuse_with is not None:
            raise self.refuse_with
        return {"bot": params["bot"], "manual": method == "teleop"}


async def _settle():
    for _ in range(5):
        await asyncio.sleep(0)


async def test_held_keys_do_not_queue_calls_the_newest_command_is_sent_next():
    calls = _SlowDaemonCalls()
    done: list[CallDone] = []
    sender = TeleopSender(calls, done.append)
    worker = asyncio.create_task(sender.run())
    try:
        sender.drive("bot0", DRIVE_KEYS["up"])
        await _settle()
        for key in ("up", "up", "left", "up", "right"):  # key repeats while the first call waits
            sender.drive("bot0", DRIVE_KEYS[key])
        await _settle()
        assert len(calls.calls) == 1
        calls.answer.set()
        await _settle()
        assert [params["angular"] for _, params in calls.calls] == [0.0, -1.5]
        sender.drive("bot0", DRIVE_KEYS["up"])
        sender.release("bot0")  # leaving teleop replaces the drive not yet sent
        calls.answer.set()
        await _settle()
        calls.answer.set()
        await _settle()
        assert [method for method, _ in calls.calls] == ["teleop", "teleop", "teleop.release"]
        assert [message.error for message in done] == [None, None, None]
        assert sender.sent == 3
    finally:
        worker.cancel()
        await asyncio.gather(worker, return_exceptions=True)


async def test_a_refused_or_lost_call_comes_back_with_the_daemons_words():
    calls = _SlowDaemonCalls()
    done: list[CallDone] = []
    sender = TeleopSender(calls, done.append)
    worker = asyncio.create_task(sender.run())
    try:
        calls.refuse_with = RemoteError(-32002, "bot0 is serving task 3")
        sender.drive("bot0", STOP)
        calls.answer.set()
        await _settle()
        calls.refuse_with = DaemonNotRunning("the daemon hung up")
        sender.drive("bot0", STOP)
        calls.answer.set()
        await _settle()
        assert [(m.method, m.error, m.code) for m in done] == [
            ("teleop", "bot0 is serving task 3", -32002),
            ("teleop", "the daemon hung up", None),
        ]
    finally:
        worker.cancel()
        await asyncio.gather(worker, return_exceptions=True)
