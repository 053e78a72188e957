"""The events log: the daemon's ``event`` notifications and the TUI's own messages."""

from __future__ import annotations

from typing import Any

from rich.text import Text
from textual.widgets import RichLog

from tui.formatting import sim_clock

MAX_EVENT_LINES = 1000

_LEVEL_STYLES = {"info": "", "warning": "yellow", "error": "bold red"}


def event_line(event: dict[str, Any]) -> Text:
    """One log line: sim time, level, source, message."""
    level = str(event.get("level", "info"))
    sim_time_s = event.get("sim_time_s")
    when = "      --" if sim_time_s is None else f"{sim_clock(sim_time_s):>8}"
    line = Text()
    line.append(f"{when} ", style="dim")
    line.append(f"{level:<7}", style=_LEVEL_STYLES.get(level, ""))
    line.append(f" {_short_source(event.get('source'))}: ", style="bold")
    line.append(str(event.get("message", "")), style=_LEVEL_STYLES.get(level, ""))
    return line


def _short_source(source: object) -> str:
    """The last part of a dotted logger name: ``fleetd.core.fleet.mission`` -> ``mission``."""
    return str(source or "?").rsplit(".", 1)[-1]


class EventsLog(RichLog):
    """Newest line last; keeps the last :data:`MAX_EVENT_LINES` lines."""

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id, max_lines=MAX_EVENT_LINES, wrap=False, markup=False)

    def add_event(self, event: dict[str, Any]) -> None:
        """Log a daemon ``event`` notification (or a TUI message shaped like one)."""
        self.write(event_line(event))

    def add_note(
        self, message: str, *, level: str = "info", sim_time_s: float | None = None
    ) -> None:
        """Log one of the TUI's own messages (source ``tui``)."""
        self.add_event(
            {"sim_time_s": sim_time_s, "level": level, "source": "tui", "message": message}
        )
