"""The control server: JSON-RPC 2.0 lines over a Unix domain socket, validated at the edge.

Only the user who runs the daemon may talk to it: the socket's directory is 0700, the socket
0600, and the peer's uid is checked on every connection (Linux ``SO_PEERCRED``). There is no
TCP listener. Every line is parsed by :mod:`fleetd.api.protocol`; a bad line gets an error
object naming the problem and the connection stays usable. A line over the size limit, a
client that does not read its replies, or one that vanishes mid-line loses its connection,
and nobody else notices.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import socket
import stat
import struct
from typing import TYPE_CHECKING, Any

from fleetd.api.protocol import (
    INTERNAL_ERROR,
    INVALID_PARAMS,
    INVALID_REQUEST,
    MAX_LINE_BYTES,
    METHOD_NOT_FOUND,
    REQUEST_TOO_LARGE,
    ProtocolError,
    error_line,
    notification_line,
    parse_request,
    reject_unknown,
    reply_line,
)

if TYPE_CHECKING:
    from collections.abc import Awaitable, Callable, Mapping
    from pathlib import Path

logger = logging.getLogger(__name__)

_DISCARD_S = 1.0
_DISCARD_BYTES = 8 * MAX_LINE_BYTES
"""After refusing an oversized line, read and drop at most this much of it, this long."""

_SUBSCRIBER_BACKLOG_BYTES = 4 << 20
"""A subscriber this far behind its stream (bytes not yet taken) is disconnected."""

SUBSCRIBE = "subscribe"
"""The built-in method that turns a connection into a notification stream too."""

_PEERCRED = struct.Struct("3i")
"""``struct ucred``: pid, uid, gid."""


class ServerError(RuntimeError):
    """The control socket cannot be served (the message names the path and why)."""


class ControlServer:
    """Serves JSON-RPC methods on a Unix socket.

    Parameters
    ----------
    path : Path
        Where the socket lives; its directory is created 0700 if missing.
    handlers : mapping of str to async callable
        Method name to ``async handler(params) -> result`` (JSON-serialisable). A handler
        raises :class:`ProtocolError` for a bad request; anything else it raises becomes an
        internal error for that request alone. ``subscribe`` is built in: it adds the
        connection to the receivers of :meth:`broadcast`.
    write_timeout_s : float
        A client that has not taken a reply after this long is disconnected, s.
    subscriber_backlog_bytes : int
        A subscriber this far behind its stream (bytes it has not taken) is disconnected.
    """

    def __init__(
        self,
        path: Path,
        handlers: Mapping[str, Callable[[dict[str, Any]], Awaitable[Any]]],
        *,
        write_timeout_s: float = 5.0,
        subscriber_backlog_bytes: int = _SUBSCRIBER_BACKLOG_BYTES,
    ) -> None:
        self.path = path
        self.handlers = dict(handlers)
        self.handlers.setdefault(SUBSCRIBE, _subscribed)
        self.write_timeout_s = write_timeout_s
        self.subscriber_backlog_bytes = subscriber_backlog_bytes
        self._server: asyncio.AbstractServer | None = None
        self._clients: set[asyncio.Task[None]] = set()
        self._subscribers: set[asyncio.StreamWriter] = set()

    @property
    def subscribers(self) -> int:
        """How many connections receive :meth:`broadcast`."""
        return len(self._subscribers)

    def broadcast(self, method: str, params: dict[str, Any]) -> None:
        """Send a notification to every subscriber without waiting for any of them.

        A subscriber more than ``subscriber_backlog_bytes`` behind is disconnected (the
        others go on).
        """
        if not self._subscribers:
            return
        line = notification_line(method, params)
        for writer in list(self._subscribers):
            transport = writer.transport
            if transport.is_closing():
                self._subscribers.discard(writer)
            elif transport.get_write_buffer_size() > self.subscriber_backlog_bytes:
                logger.info("control client dropped: it did not read its stream")
                self._subscribers.discard(writer)
                transport.abort()
            else:
                writer.write(line)

    async def start(self) -> None:
        """Create the directory and the socket and start accepting clients.

        Raises
        ------
        ServerError
            When another process serves this path, or the directory is not this user's.
        """
        directory = self.path.parent
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = directory.stat()
        if info.st_uid != os.getuid():
            raise ServerError(f"{directory}: owned by uid {info.st_uid}, not by this user")
        if stat.S_IMODE(info.st_mode) & 0o077:
            directory.chmod(0o700)
        await self._remove_stale_socket()
        self._server = await asyncio.start_unix_server(
            self._serve_client, path=str(self.path), limit=MAX_LINE_BYTES + 1
        )
        self.path.chmod(0o600)
        logger.info("control socket at %s", self.path)

    async def close(self) -> None:
        """Stop accepting, drop every client and remove the socket."""
        if self._server is not None:
            self._server.close()
            for task in list(self._clients):
                task.cancel()
            await asyncio.gather(*self._clients, return_exceptions=True)
            await self._server.wait_closed()
            self._server = None
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()

    async def __aenter__(self) -> ControlServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def _remove_stale_socket(self) -> None:
        """Remove a socket left by a dead daemon; refuse to steal a live one's path."""
        if not self.path.exists() and not self.path.is_symlink():
            return
        if not stat.S_ISSOCK(self.path.lstat().st_mode):
            raise ServerError(f"{self.path}: exists and is not a socket; remove it first")
        try:
            _, writer = await asyncio.open_unix_connection(str(self.path))
        except (ConnectionRefusedError, FileNotFoundError):
            self.path.unlink()
            return
        writer.close()
        with contextlib.suppress(ConnectionError, OSError):
            await writer.wait_closed()
        raise ServerError(f"{self.path}: another daemon is serving this socket")

    async def _serve_client(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._clients.add(task)
        try:
            if not _same_user(writer):
                await self._send(
                    writer, error_line(ProtocolError(INVALID_REQUEST, "not your daemon"))
                )
                return
            while True:
                try:
                    line = await reader.readuntil(b"\n")
                except asyncio.LimitOverrunError:
                    error = ProtocolError(
                        REQUEST_TOO_LARGE,
                        f"request line over {MAX_LINE_BYTES} bytes; closing the connection",
                        data={"limit": MAX_LINE_BYTES},
                    )
                    if await self._send(writer, error_line(error)):
                        await _discard_rest(reader, writer)
                    return
                except asyncio.IncompleteReadError:
                    return  # the client hung up (perhaps mid-line)
                reply = await self._answer(line, writer)
                if reply is not None and not await self._send(writer, reply):
                    return
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            self._clients.discard(task)
            self._subscribers.discard(writer)
            writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await writer.wait_closed()

    async def _answer(self, line: bytes, writer: asyncio.StreamWriter) -> bytes | None:
        """The reply line to one request line (None for a notification)."""
        try:
            request = parse_request(line, self.handlers)
        except ProtocolError as error:
            # these codes come after the id was read: without one it was a notification
            notification = error.id is None and error.code in (METHOD_NOT_FOUND, INVALID_PARAMS)
            return None if notification else error_line(error)
        try:
            result = await self.handlers[request.method](request.params)
            if request.method == SUBSCRIBE:
                self._subscribers.add(writer)
            reply = reply_line(request.id, result)
        except ProtocolError as error:
            error.id = request.id
            reply = error_line(error)
        except Exception:
            logger.exception("control method %s failed", request.method)
            reply = error_line(
                ProtocolError(
                    INTERNAL_ERROR, f"{request.method} failed inside the daemon (see its log)",
                    request_id=request.id,
                )
            )  # fmt: skip
        return None if request.id is None else reply

    async def _send(self, writer: asyncio.StreamWriter, line: bytes) -> bool:
        """Write one line; False (and the client is dropped) if it does not take it in time."""
        writer.write(line)
        try:
            await asyncio.wait_for(writer.drain(), self.write_timeout_s)
        except (TimeoutError, ConnectionError):
            logger.info("control client dropped: it did not read its replies")
            return False
        return True


async def _subscribed(params: dict[str, Any]) -> dict[str, Any]:
    reject_unknown(params, ())
    return {"subscribed": True}


async def _discard_rest(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    """Half-close and swallow what the client is still sending, a little while at most.

    Closing a socket with unread input resets it, and the client would lose the error reply
    it is about to read; after the reply, only end-of-file comes its way.
    """
    with contextlib.suppress(ConnectionError, OSError):
        writer.write_eof()
    deadline = asyncio.get_running_loop().time() + _DISCARD_S
    swallowed = 0
    with contextlib.suppress(ConnectionError, OSError, TimeoutError):
        while swallowed < _DISCARD_BYTES:
            left = deadline - asyncio.get_running_loop().time()
            chunk = await asyncio.wait_for(reader.read(1 << 16), max(left, 0.0))
            if not chunk:
                return
            swallowed += len(chunk)


def _same_user(writer: asyncio.StreamWriter) -> bool:
    """True when the peer runs as this process's user (always True where unknowable)."""
    peer = writer.get_extra_info("socket")
    option = getattr(socket, "SO_PEERCRED", None)
    if peer is None or option is None:
        return True
    credentials = peer.getsockopt(socket.SOL_SOCKET, option, _PEERCRED.size)
    _, uid, _ = _PEERCRED.unpack(credentials)
    return uid == os.getuid()
