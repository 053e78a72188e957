"""Sends teleop calls one at a time, always the newest: a held arrow key must not queue calls."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING, Any

from fleetd.api.client import DaemonNotRunning, RemoteError
from tui.messages import CallDone
from tui.teleop import teleop_params

if TYPE_CHECKING:
    from collections.abc import Awaitable, Callable

    from textual.message import Message

    from tui.teleop import DriveCommand


class TeleopSender:
    """The latest wanted ``teleop`` / ``teleop.release`` call, sent when the previous one returns.

    Parameters
    ----------
    call : async callable
        ``call(method, **params)``, e.g. :meth:`tui.connection.DaemonLink.call`.
    post : callable
        Receives a :class:`CallDone` for every call sent.
    """

    def __init__(
        self, call: Callable[..., Awaitable[Any]], post: Callable[[Message], object]
    ) -> None:
        self._call = call
        self._post = post
        self._wanted: tuple[str, dict[str, Any]] | None = None
        self._wake = asyncio.Event()
        self.sent = 0
        """Calls sent so far."""

    def drive(self, bot: str, command: DriveCommand) -> None:
        """Send ``command`` to ``bot`` next (replacing a command not sent yet)."""
        self._want("teleop", teleop_params(bot, command))

    def release(self, bot: str) -> None:
        """Give ``bot`` back to autonomy next (replacing a command not sent yet)."""
        self._want("teleop.release", {"bot": bot})

    def _want(self, method: str, params: dict[str, Any]) -> None:
        self._wanted = (method, params)
        self._wake.set()

    async def run(self) -> None:
        """Send wanted calls until cancelled (the app's teleop worker)."""
        while True:
            await self._wake.wait()
            self._wake.clear()
            if self._wanted is None:
                continue
            method, params = self._wanted
            self._wanted = None
            self.sent += 1
            try:
                result = await self._call(method, **params)
            except RemoteError as error:
                self._post(CallDone(method, params, error=error.message, code=error.code))
            except (DaemonNotRunning, TimeoutError) as error:
                self._post(CallDone(method, params, error=str(error) or "no reply from the daemon"))
            else:
                self._post(CallDone(method, params, result=result))
