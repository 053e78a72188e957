"""The fleetd terminal UI: ``FleetApp`` (layout, key bindings, message handling) and ``run_tui``."""

from __future__ import annotations

import contextlib
import functools
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar

from textual import on
from textual.app import App
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.widgets import Footer

from fleetd.api.client import DaemonNotRunning, RemoteError
from tui.connection import DaemonLink
from tui.formatting import daemon_clock, point_text
from tui.map_overlays import overlays_from_snapshot
from tui.messages import (
    CallDone,
    DaemonExited,
    EventArrived,
    LinkDown,
    LinkUp,
    MapArrived,
    MapClicked,
    SnapshotArrived,
    TasksListed,
)
from tui.screens.help_screen import HelpScreen
from tui.teleop import DRIVE_KEYS, STOP, TeleopState
from tui.teleop_sender import TeleopSender
from tui.widgets.events_log import EventsLog
from tui.widgets.header_bar import HeaderBar
from tui.widgets.line_table import LineTable
from tui.widgets.map_view import MapView
from tui.widgets.robots_table import RobotsTable
from tui.widgets.tasks_table import TasksTable

if TYPE_CHECKING:
    from collections.abc import Callable

    from textual.app import ComposeResult
    from textual.worker import Worker

M = TypeVar("M")

SILENCE_S = 3.0
"""Wall time without a snapshot after which the picture is marked out of date, s."""

_DIGIT_BINDINGS = [
    Binding(str(index), f"select_robot({index})", "robot", show=index == 0, key_display="0-9")
    for index in range(10)
]


def _while_running(handler: Callable[[FleetApp, M], None]) -> Callable[[FleetApp, M], None]:
    """Drop a message that arrives while the app shuts down (its widgets are being removed)."""

    @functools.wraps(handler)
    def handle(app: FleetApp, message: M) -> None:
        if app.is_running:
            handler(app, message)

    return handle


class InProcessDaemon(Protocol):
    """A daemon the app runs in its own event loop (``fleetd run`` with the TUI)."""

    async def run(self) -> int: ...

    def stop(self) -> None: ...


class FleetApp(App[int]):
    """Watch and steer a fleetd daemon.

    Parameters
    ----------
    socket_path : Path
        The daemon's control socket.
    daemon : InProcessDaemon, optional
        Run this daemon in the app's event loop from mount until quit; the app keeps
        trying the socket until it appears, and its exit code becomes the app's.
    connect : bool
        False: do not open the socket (tests feed the app recorded messages instead).
    """

    CSS_PATH = "fleetd.tcss"
    TITLE = "fleetd"
    AUTO_FOCUS = "#map"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("q", "quit", "Quit"),
        Binding("question_mark", "help", "Help"),
        Binding("t", "toggle_teleop", "Teleop"),
        Binding("escape", "leave_teleop", "Leave teleop", show=False),
        Binding("up", "drive('up')", "drive", priority=True, key_display="↑↓←→"),
        Binding("down", "drive('down')", "drive", priority=True, show=False),
        Binding("left", "drive('left')", "drive", priority=True, show=False),
        Binding("right", "drive('right')", "drive", priority=True, show=False),
        Binding("space", "drive('space')", "stop", priority=True),
        Binding("p", "toggle_exploration", "Pause"),
        Binding("s", "save_map", "Save map"),
        Binding("plus,equals_sign", "zoom(-1)", "Zoom", key_display="+/-"),
        Binding("minus", "zoom(1)", "Zoom out", show=False),
        Binding("c", "fit_map", "Fit", show=False),
        Binding("f", "follow", "Follow"),
        Binding("r", "reconnect", "Reconnect"),
        *_DIGIT_BINDINGS,
    ]

    def __init__(
        self,
        socket_path: Path,
        *,
        daemon: InProcessDaemon | None = None,
        connect: bool = True,
    ) -> None:
        super().__init__()
        self.socket_path = Path(socket_path)
        self.daemon = daemon
        self.connect = connect
        self.link = DaemonLink(self.socket_path, self.post_message)
        self.teleop_sender = TeleopSender(self.link.call, self.post_message)
        self.teleop = TeleopState()
        self.connected = False
        self.status: dict[str, Any] | None = None
        self.daemon_exit_code: int | None = None
        self._daemon_worker: Worker[None] | None = None
        self._quitting = False
        self._last_snapshot_s = time.monotonic()
        self._silent = False

    # -- layout -----------------------------------------------------------------------------

    def compose(self) -> ComposeResult:
        yield HeaderBar(id="header")
        with Horizontal(id="main"):
            yield MapView(id="map")
            with Vertical(id="side"):
                yield RobotsTable(id="robots")
                yield TasksTable(id="tasks")
        yield EventsLog(id="events")
        yield Footer()

    def on_mount(self) -> None:
        self.query_one(RobotsTable).border_title = "robots"
        self.query_one(TasksTable).border_title = "tasks"
        self.query_one(EventsLog).border_title = "events"
        if self.daemon is not None:
            self._daemon_worker = self.run_worker(
                self._run_daemon(), name="daemon", group="daemon", exit_on_error=False
            )
        self._show_link_down("connecting", 0.0)
        if self.connect:
            self.set_interval(1.0, self._check_silence)
            self.run_worker(self.link.run(), name="link", group="link", exit_on_error=False)
            self.run_worker(
                self.teleop_sender.run(), name="teleop", group="teleop", exit_on_error=False
            )

    async def _run_daemon(self) -> None:
        assert self.daemon is not None
        try:
            code = await self.daemon.run()
        except Exception as error:  # shown in the UI; the app stays up to show it
            self.daemon_exit_code = 1
            self.post_message(DaemonExited(1, f"{type(error).__name__}: {error}"))
        else:
            self.daemon_exit_code = code
            self.post_message(DaemonExited(code))

    # -- the daemon's messages --------------------------------------------------------------

    @_while_running
    def on_link_up(self, message: LinkUp) -> None:
        self.connected = True
        self._silent = False
        self._last_snapshot_s = time.monotonic()
        self._set_stale(False)
        self.note(f"connected to the daemon at {message.socket}")

    @_while_running
    def on_link_down(self, message: LinkDown) -> None:
        was_connected = self.connected
        self.connected = False
        self._show_link_down(message.reason, message.retry_in_s)
        if was_connected:
            self.note(f"disconnected: {message.reason}", level="warning")
        if self.teleop.active:
            self.teleop = TeleopState()
            self.refresh_bindings()

    @_while_running
    def on_snapshot_arrived(self, message: SnapshotArrived) -> None:
        snapshot = message.snapshot
        self.status = snapshot.get("status") or {}
        self._last_snapshot_s = time.monotonic()
        with self.batch_update():  # one screen update for header, tables and map
            if self._silent and self.connected:
                self._silent = False
                self._set_stale(False)
            if self.connected:
                self.query_one(HeaderBar).show_live(self.status, driving=self.teleop.bot)
            self.query_one(RobotsTable).show_robots(snapshot.get("robots") or ())
            tasks = snapshot.get("tasks") or ()
            self.query_one(TasksTable).merge_tasks(tasks, daemon_clock(self.status))
            self.query_one(MapView).show_overlays(overlays_from_snapshot(snapshot))

    @_while_running
    def on_event_arrived(self, message: EventArrived) -> None:
        self.query_one(EventsLog).add_event(message.event)

    @_while_running
    def on_map_arrived(self, message: MapArrived) -> None:
        self.query_one(MapView).show_map(message.grid)

    @_while_running
    def on_tasks_listed(self, message: TasksListed) -> None:
        self.query_one(TasksTable).merge_tasks(message.tasks, daemon_clock(self.status))

    @_while_running
    def on_daemon_exited(self, message: DaemonExited) -> None:
        self.daemon_exit_code = message.code
        if message.error is not None:
            self.note(f"the daemon stopped with an error: {message.error}", level="error")
            self.notify(message.error, title="daemon failed", severity="error", timeout=10)
            return
        self.note(f"the daemon stopped (exit code {message.code})")
        if not self._quitting:  # stopped by a signal or finished: the app ends with it
            self.exit(message.code)

    # -- the user's requests ----------------------------------------------------------------

    @_while_running
    def on_map_clicked(self, message: MapClicked) -> None:
        params = {"x": round(message.x_m, 3), "y": round(message.y_m, 3)}
        self.call_daemon("task.submit", params)

    @_while_running
    def on_call_done(self, message: CallDone) -> None:
        if message.error is not None:
            self._call_failed(message)
            return
        result = message.result
        if message.method == "task.submit":
            text = f"task {result['id']} added at {point_text(result['x'], result['y'])}"
            self.query_one(TasksTable).merge_tasks([result], daemon_clock(self.status))
            self.note(text)
            self.notify(text, timeout=3)
        elif message.method in ("exploration.pause", "exploration.resume"):
            self.note(f"exploration {result.get('exploration', '?')}")
        elif message.method == "map.save":
            self.note(f"map saved: {result.get('yaml')}")
            self.notify(f"map saved to {result.get('yaml')}", timeout=5)
        elif message.method == "teleop.release":
            self.note(f"{message.params['bot']} is back under autonomy")

    def _call_failed(self, message: CallDone) -> None:
        what = f"{message.method} failed: {message.error}"
        self.note(what, level="error")
        self.notify(str(message.error), title=f"{message.method} failed", severity="error")
        if message.method == "teleop" and self.teleop.bot == message.params.get("bot"):
            self.teleop = TeleopState()
            self._refresh_header()
            self.refresh_bindings()

    def call_daemon(self, method: str, params: dict[str, Any]) -> None:
        """Run one daemon call in a worker; its result comes back as :class:`CallDone`."""
        self.run_worker(self._call(method, params), group="calls", exit_on_error=False)

    async def _call(self, method: str, params: dict[str, Any]) -> None:
        try:
            result = await self.link.call(method, **params)
        except RemoteError as error:
            self.post_message(CallDone(method, params, error=error.message, code=error.code))
        except (DaemonNotRunning, TimeoutError) as error:
            self.post_message(CallDone(method, params, error=str(error) or "no reply"))
        else:
            self.post_message(CallDone(method, params, result=result))

    @on(LineTable.Highlighted, "#robots")
    def _robot_highlighted(self, event: LineTable.Highlighted) -> None:
        self.query_one(MapView).select(event.key)

    @property
    def selected_bot(self) -> str | None:
        """The robot under the robots table's cursor."""
        return self.query_one(RobotsTable).highlighted_key

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action in ("drive", "leave_teleop"):
            # not driving: the arrows fall through to the focused widget (map pan, table cursor)
            return self.teleop.active
        return True

    def action_select_robot(self, index: int) -> None:
        table = self.query_one(RobotsTable)
        if index < table.row_count:
            table.move_cursor(row=index)
        else:
            self.note(f"there is no robot {index}", level="warning")

    def action_toggle_teleop(self) -> None:
        if self.teleop.active:
            self.action_leave_teleop()
            return
        bot = self.selected_bot
        if bot is None:
            self.note("select a robot first (0-9 or the robots table)", level="warning")
            return
        if not self.connected:
            self.note("cannot drive: not connected to the daemon", level="error")
            return
        self.teleop = TeleopState(bot)
        self.teleop_sender.drive(bot, STOP)  # takes the robot out of autonomy, standing still
        self.note(f"driving {bot}: arrows move it, space stops, t or esc gives it back")
        self._refresh_header()
        self.refresh_bindings()

    def action_leave_teleop(self) -> None:
        if self.teleop.bot is None:
            return
        self.teleop_sender.release(self.teleop.bot)
        self.teleop = TeleopState()
        self._refresh_header()
        self.refresh_bindings()

    def action_drive(self, key: str) -> None:
        if self.teleop.bot is not None:
            self.teleop_sender.drive(self.teleop.bot, DRIVE_KEYS[key])

    def action_toggle_exploration(self) -> None:
        exploration = (self.status or {}).get("exploration")
        if exploration == "complete":
            self.note("exploration is complete: nothing to pause", level="warning")
            return
        paused = exploration == "paused"
        self.call_daemon("exploration.resume" if paused else "exploration.pause", {})

    def action_save_map(self) -> None:
        directory = Path.cwd() / f"fleetd-map-{time.strftime('%Y%m%d-%H%M%S')}"
        self.call_daemon("map.save", {"dir": str(directory)})

    def action_zoom(self, steps: int) -> None:
        self.query_one(MapView).zoom(steps)

    def action_fit_map(self) -> None:
        self.query_one(MapView).fit()

    def action_follow(self) -> None:
        map_view = self.query_one(MapView)
        target = self.selected_bot
        map_view.follow(None if map_view.following == target else target)

    def action_reconnect(self) -> None:
        self.note("reconnecting")
        self.link.reconnect()

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def action_quit(self) -> None:
        if self._quitting:
            self.note("still stopping the daemon…", level="warning")
            return
        self._quitting = True
        self.run_worker(self._stop_and_exit(), name="quit", group="quit", exit_on_error=False)

    async def _stop_and_exit(self) -> None:
        """Give a driven robot back, stop an in-process daemon, then exit with its code."""
        if self.teleop.bot is not None and self.link.connected:
            with contextlib.suppress(DaemonNotRunning, RemoteError, TimeoutError):
                await self.link.call("teleop.release", bot=self.teleop.bot)
        worker = self._daemon_worker
        if self.daemon is not None and worker is not None and not worker.is_finished:
            self.query_one(HeaderBar).show_stopping()
            self.daemon.stop()
            await worker.wait()
        self.exit(self.daemon_exit_code if self.daemon_exit_code is not None else 0)

    # -- helpers ----------------------------------------------------------------------------

    def note(self, message: str, *, level: str = "info") -> None:
        """Write one of the TUI's own lines to the events log."""
        sim_time_s = None if self.status is None else self.status.get("sim_time_s")
        self.query_one(EventsLog).add_note(message, level=level, sim_time_s=sim_time_s)

    def _check_silence(self) -> None:
        """A daemon that stops sending (hung, stopped) must not look live: mark it out of date."""
        silent_s = time.monotonic() - self._last_snapshot_s
        if not self.connected or self.status is None or silent_s < SILENCE_S:
            return
        if not self._silent:
            self._silent = True
            self._set_stale(True)
            self.note(f"no snapshot from the daemon for {silent_s:.0f} s", level="warning")
        self.query_one(HeaderBar).show_silent(self.status, silent_s)

    def _refresh_header(self) -> None:
        if self.connected and self.status is not None:
            self.query_one(HeaderBar).show_live(self.status, driving=self.teleop.bot)

    def _show_link_down(self, reason: str, retry_in_s: float) -> None:
        header = self.query_one(HeaderBar)
        if self._quitting:
            pass  # the header says that the daemon is stopping
        elif self._daemon_starting:
            header.show_starting(str(self.socket_path))
        else:
            header.show_disconnected(reason, retry_in_s, self.status)
        self._set_stale(True)

    @property
    def _daemon_starting(self) -> bool:
        """An in-process daemon runs but has not served a connection yet."""
        worker = self._daemon_worker
        return worker is not None and not worker.is_finished and self.status is None

    def _set_stale(self, stale: bool) -> None:
        self.query_one(MapView).set_stale(stale)
        tables = ((self.query_one(RobotsTable), "robots"), (self.query_one(TasksTable), "tasks"))
        for table, name in tables:
            table.set_class(stale, "-stale")
            table.refresh()
            table.border_title = f"{name} · STALE (disconnected)" if stale else name


def run_tui(socket_path: Path, daemon: InProcessDaemon | None = None) -> int:
    """Run the TUI until the user quits; the exit code (the in-process daemon's, if any)."""
    app = FleetApp(socket_path, daemon=daemon)
    result = app.run()
    if app.daemon_exit_code is not None:
        return app.daemon_exit_code
    return result if isinstance(result, int) else (app.return_code or 0)
