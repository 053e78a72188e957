"""The one-line header: sim time, RTF, coverage, mode, robots, queue; or DISCONNECTED."""

from __future__ import annotations

from typing import Any

from rich.text import Text
from textual.widgets import Static

from tui.formatting import queue_text, sim_clock

_SEPARATOR = " │ "


def live_header(status: dict[str, Any], *, driving: str | None = None) -> Text:
    """The header while connected, from a ``status`` object."""
    parts = [
        Text("fleetd", style="bold"),
        Text(f"sim {sim_clock(status.get('sim_time_s', 0.0))}"),
        Text(f"RTF {status.get('real_time_factor', 0.0):.1f}×"),
        Text(f"coverage {100 * status.get('coverage', 0.0):.1f} %"),
        Text(_mode(status), style="bold"),
        Text(f"robots {_robots_online(status)}/{status.get('robots', 0)} online"),
        Text(f"queue {queue_text(status.get('queue'))}"),
    ]
    if driving:
        parts.append(Text(f"TELEOP {driving}", style="bold reverse"))
    return Text(_SEPARATOR).join(parts)


def disconnected_header(reason: str, retry_in_s: float, last_status: dict[str, Any] | None) -> Text:
    """The header while the daemon is away: what failed, the next try, what was last seen."""
    retry = "retrying now" if retry_in_s <= 0 else f"retry in {retry_in_s:.1f} s (r: now)"
    parts = [Text("DISCONNECTED", style="bold"), Text(retry)]
    if last_status is not None:
        parts.append(Text(f"last seen at sim {sim_clock(last_status.get('sim_time_s', 0.0))}"))
    parts.append(Text(reason))  # last: it can be long (a socket path)
    return Text(_SEPARATOR).join(parts)


def _robots_online(status: dict[str, Any]) -> int:
    return int(status.get("robots_online", status.get("robots", 0)))


def _mode(status: dict[str, Any]) -> str:
    mode = str(status.get("phase", "?"))
    exploration = status.get("exploration")
    if exploration == "paused":
        mode += " (exploration paused)"
    return mode


class HeaderBar(Static):
    """:func:`live_header`, or :func:`disconnected_header` with the ``-disconnected`` class."""

    def show_live(self, status: dict[str, Any], *, driving: str | None = None) -> None:
        """Connected: the fleet's status."""
        self.remove_class("-disconnected", "-busy")
        self._show(live_header(status, driving=driving))

    def show_silent(self, status: dict[str, Any], silent_s: float) -> None:
        """Connected, but no snapshot for ``silent_s``: the numbers shown may be out of date."""
        self.add_class("-disconnected")
        warning = Text(f"NO UPDATES for {silent_s:.0f} s", style="bold")
        self._show(Text(_SEPARATOR).join([warning, live_header(status)]))

    def show_disconnected(
        self, reason: str, retry_in_s: float, last_status: dict[str, Any] | None
    ) -> None:
        """Not connected: say so plainly."""
        self.remove_class("-busy")
        self.add_class("-disconnected")
        self._show(disconnected_header(reason, retry_in_s, last_status))

    def show_starting(self, socket: str) -> None:
        """The in-process daemon is starting: its socket is not there yet."""
        self.remove_class("-disconnected")
        self.add_class("-busy")
        self._show(Text(f"starting the daemon… (socket {socket})", style="bold"))

    def show_stopping(self) -> None:
        """The in-process daemon is finishing its slice before the app exits."""
        self.add_class("-busy")
        self._show(Text("stopping the daemon…", style="bold"))

    def _show(self, text: Text) -> None:
        # one line, always: no layout pass (a layout re-renders the whole screen)
        self.update(text, layout=False)
