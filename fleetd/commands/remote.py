"""One request to the running daemon, each way it can fail being one exception of one family.

The client commands call :func:`call_daemon` and let :class:`ClientError` propagate; the
command line turns the three kinds into the exit codes 3 (not running), 2 (bad input) and
1 (anything else).
"""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

from fleetd.api.client import DaemonNotRunning, FleetClient, RemoteError
from fleetd.api.protocol import INVALID_PARAMS

if TYPE_CHECKING:
    from pathlib import Path

START_HINT = "start one with `fleetd run --headless` (with the same --config or --socket)"
"""What to tell a user who has no daemon running."""

CONNECT_TIMEOUT_S = 5.0
"""Longest wait for the daemon to accept the connection, s (wall time)."""


class ClientError(Exception):
    """A client command that got no result from the daemon; the message says why."""


class DaemonUnreachable(ClientError):
    """Nobody serves the socket: no file there, a stale file, or the daemon hung up.

    Parameters
    ----------
    socket : Path
        Where the client looked.
    reason : str
        What the connection attempt found, naming ``socket``.
    """

    def __init__(self, socket: Path, reason: str) -> None:
        super().__init__(f"{reason}; {START_HINT}")
        self.socket = socket
        self.reason = reason


class RequestRejected(ClientError):
    """The daemon refused the request's input (JSON-RPC -32602); the message names the field."""


class RequestFailed(ClientError):
    """The daemon could not do it for another reason, or gave no reply in time."""


def call_daemon(socket: Path, method: str, *, reply_timeout_s: float = 30.0, **params: Any) -> Any:
    """Send one request to the daemon at ``socket`` and return its result.

    Parameters
    ----------
    socket : Path
        The daemon's control socket.
    method : str
        A method of the control API (docs/control-api.md).
    reply_timeout_s : float
        Longest wait for the reply, s (wall time).
    **params
        The request's params.

    Raises
    ------
    DaemonUnreachable
        No daemon accepts connections at ``socket``, or it hung up before replying.
    RequestRejected
        The daemon answered -32602 (bad params).
    RequestFailed
        Any other error answer, no reply within ``reply_timeout_s``, or a socket that
        cannot be opened (permissions, path too long).
    """
    return asyncio.run(_call(socket, method, reply_timeout_s, params))


async def _call(socket: Path, method: str, reply_timeout_s: float, params: dict[str, Any]) -> Any:
    try:
        client = await FleetClient.connect(socket, timeout_s=CONNECT_TIMEOUT_S)
    except DaemonNotRunning as error:
        raise DaemonUnreachable(socket, str(error)) from None
    except OSError as error:
        raise RequestFailed(f"cannot connect to {socket}: {error.strerror or error}") from None
    try:
        return await client.call(method, reply_timeout_s, **params)
    except RemoteError as error:
        if error.code == INVALID_PARAMS:
            raise RequestRejected(_with_field(error)) from None
        raise RequestFailed(f"the daemon refused {method}: {error.message}") from None
    except DaemonNotRunning as error:
        raise DaemonUnreachable(socket, f"{error} (socket {socket})") from None
    except TimeoutError:
        raise RequestFailed(
            f"no reply to {method} from {socket} within {reply_timeout_s:g} s"
        ) from None
    finally:
        await client.close()


def _with_field(error: RemoteError) -> str:
    """The daemon's message, with the parameter it names appended if the text does not say it."""
    field = error.data.get("field") if isinstance(error.data, dict) else None
    if not isinstance(field, str):
        return error.message
    name = field.removeprefix("params.")
    return error.message if name in error.message else f"{error.message} ({field})"
