"""The daemon's client side: JSON-RPC calls and the notification stream over its Unix socket.

One connection carries requests (matched to replies by id, so calls may overlap) and, after
``subscribe``, the daemon's ``snapshot`` and ``event`` notifications. The CLI and the
terminal UI both talk to the daemon only through this class.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import AsyncIterator
    from pathlib import Path

_READ_LIMIT = 64 << 20
"""Longest reply line the client accepts (a big merged map), bytes."""


class DaemonNotRunning(ConnectionError):
    """Nobody serves the socket (missing, refused, or it hung up)."""


class RemoteError(Exception):
    """The daemon refused a request: its JSON-RPC ``code``, ``message`` and ``data``."""

    def __init__(self, code: int, message: str, data: Any = None) -> None:
        super().__init__(code, message)
        self.code = code
        self.message = message
        self.data = data

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True, slots=True)
class Notification:
    """One streamed message from the daemon: ``method`` (``snapshot``, ``event``) and params."""

    method: str
    params: dict[str, Any]


class FleetClient:
    """An open connection to a daemon.

    Use :meth:`connect` (or ``async with FleetClient.connect(path)``), then :meth:`call`;
    after ``await client.call("subscribe")``, iterate :meth:`notifications`.
    """

    def __init__(
        self,
        reader: asyncio.StreamReader,
        writer: asyncio.StreamWriter,
        request_timeout_s: float = 30.0,
    ) -> None:
        self.request_timeout_s = request_timeout_s
        """How long :meth:`call` waits for a reply, s."""
        self._reader = reader
        self._writer = writer
        self._next_id = 0
        self._pending: dict[int, asyncio.Future[Any]] = {}
        self._notifications: asyncio.Queue[Notification | None] = asyncio.Queue(maxsize=256)
        self._closed = False
        self._reading = asyncio.get_running_loop().create_task(self._read_replies())

    @classmethod
    async def connect(cls, path: Path, timeout_s: float = 5.0) -> FleetClient:
        """Open a connection to the daemon at ``path``.

        Raises
        ------
        DaemonNotRunning
            No socket there, or nobody accepts on it.
        """
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_unix_connection(str(path), limit=_READ_LIMIT), timeout_s
            )
        except (FileNotFoundError, ConnectionRefusedError, TimeoutError) as error:
            raise DaemonNotRunning(f"no fleetd daemon at {path} ({_why(error)})") from None
        return cls(reader, writer)

    @property
    def connected(self) -> bool:
        """False once the daemon hung up or :meth:`close` was called."""
        return not self._closed

    async def call(self, method: str, timeout_s: float | None = None, /, **params: Any) -> Any:
        """Send one request and wait for its result.

        ``timeout_s`` (positional only: every keyword is a request parameter, and teleop has a
        ``timeout_s`` of its own) bounds the wait; None waits ``request_timeout_s``.

        Raises
        ------
        RemoteError
            The daemon answered with an error object.
        DaemonNotRunning
            The connection is gone (before or while waiting).
        TimeoutError
            No reply in time.
        """
        if self._closed:
            raise DaemonNotRunning("the connection to the daemon is closed")
        self._next_id += 1
        request_id = self._next_id
        reply: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._pending[request_id] = reply
        message = {"jsonrpc": "2.0", "id": request_id, "method": method, "params": params}
        try:
            self._writer.write(json.dumps(message, allow_nan=False).encode() + b"\n")
            await self._writer.drain()
            wait = self.request_timeout_s if timeout_s is None else timeout_s
            return await asyncio.wait_for(reply, wait)
        except (ConnectionError, OSError) as error:
            raise DaemonNotRunning(f"the daemon hung up ({_why(error)})") from None
        finally:
            self._pending.pop(request_id, None)

    async def notifications(self) -> AsyncIterator[Notification]:
        """The streamed notifications, until the daemon hangs up."""
        while True:
            item = await self._notifications.get()
            if item is None:
                return
            yield item

    async def close(self) -> None:
        """Hang up."""
        self._writer.close()
        with contextlib.suppress(ConnectionError, OSError):
            await self._writer.wait_closed()
        self._reading.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._reading

    async def __aenter__(self) -> FleetClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def _read_replies(self) -> None:
        try:
            while True:
                line = await self._reader.readline()
                if not line:
                    break
                self._dispatch(json.loads(line))
        except (ConnectionError, OSError, ValueError, asyncio.LimitOverrunError):
            pass
        finally:
            self._closed = True
            for reply in self._pending.values():
                if not reply.done():
                    reply.set_exception(DaemonNotRunning("the daemon hung up"))
            with contextlib.suppress(asyncio.QueueFull):
                self._notifications.put_nowait(None)

    def _dispatch(self, message: dict[str, Any]) -> None:
        if "method" in message:  # a notification: drop the oldest when the reader lags
            if self._notifications.full():
                self._notifications.get_nowait()
            self._notifications.put_nowait(Notification(message["method"], message["params"]))
            return
        reply = self._pending.get(message.get("id"))  # type: ignore[arg-type]
        if reply is None or reply.done():
            return
        if "error" in message:
            error = message["error"]
            reply.set_exception(RemoteError(error["code"], error["message"], error.get("data")))
        else:
            reply.set_result(message.get("result"))


def _why(error: BaseException) -> str:
    if isinstance(error, TimeoutError):
        return "connecting timed out"
    if isinstance(error, OSError):
        return error.strerror or type(error).__name__
    return str(error)
