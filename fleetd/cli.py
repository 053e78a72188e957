"""The `fleetd` command line: parse, load and validate the config, set up logging, run."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleetd import __version__

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.config import FleetConfig

logger = logging.getLogger("fleetd")

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_DAEMON_NOT_RUNNING = 3

_CLIENT_EPILOG = (
    "exit codes: 0 ok, 1 failure, 2 bad input (the daemon's message names the field), "
    "3 no daemon running on the socket"
)
_TASK_STATES = ("pending", "active", "succeeded", "failed", "canceled")

# command-line flag -> dotted config key it overrides
_EXPLORE_FLAGS = {
    "world": "world.name",
    "robots": "robots.count",
    "strategy": "exploration.strategy",
    "planner": "planning.planner",
    "merger": "merging.merger",
    "allocator": "allocation.allocator",
    "until_coverage": "exploration.until_coverage",
    "max_sim_time": "run.max_sim_time_s",
    "out": "run.out_dir",
    "database": "tasks.database",
    "socket": "run.socket",
}


class UsageError(Exception):
    """Bad input from the user: a config, plugin, map or option problem (exit code 2)."""


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="fleetd.toml to load (every key has a default)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one config key, e.g. --set sim.lidar_hz=10 (repeatable)",
    )
    parser.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")


def _add_fleet(parser: argparse.ArgumentParser) -> None:
    """The world, fleet and queue flags of the commands that serve tasks."""
    parser.add_argument(
        "--world", help="built-in world (office, maze, warehouse, cave) or map YAML"
    )
    parser.add_argument("--robots", type=int, help="number of robots (1..16)")
    parser.add_argument("--seed", type=int, help="seed of the world generator and the simulation")
    parser.add_argument(
        "--database", help="task queue SQLite file (default: tasks.db in run.state_dir)"
    )


def _add_plugins(parser: argparse.ArgumentParser) -> None:
    """The flags choosing the plugin of each role (``fleetd plugins`` lists them)."""
    parser.add_argument(
        "--strategy", help="exploration strategy plugin (built in: frontier, rrtstar)"
    )
    parser.add_argument("--planner", help="planner plugin (built in: astar, ompl)")
    parser.add_argument("--merger", help="map merger plugin (built in: logodds, overlap)")
    parser.add_argument(
        "--allocator", help="allocator plugin (built in: hungarian, greedy, nearest)"
    )


def _add_client(parser: argparse.ArgumentParser) -> None:
    """The flags of the commands that talk to a running daemon."""
    parser.add_argument(
        "--socket",
        help="the daemon's control socket (default: run.socket, else "
        "$XDG_RUNTIME_DIR/fleetd/fleetd.sock, else fleetd.sock in run.state_dir)",
    )
    _add_common(parser)


def _finite_float(text: str) -> float:
    """A coordinate argument: a finite number (JSON has no NaN or Infinity)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def _add_client_commands(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """``status``, ``task add|list|cancel`` and ``map save``: requests to a running daemon."""
    status = commands.add_parser(
        "status",
        help="the running daemon's state: sim time, phase, coverage, robots, queue",
        epilog=_CLIENT_EPILOG,
    )
    _add_client(status)

    task = commands.add_parser("task", help="queue, list and cancel navigation tasks")
    actions = task.add_subparsers(dest="task_action", required=True, metavar="ACTION")
    add = actions.add_parser(
        "add",
        help="queue a goal for the fleet",
        description="Queue a navigation goal at (X, Y) in the shared map frame. Negative "
        "coordinates work as they are (fleetd task add -1.5 2).",
        epilog=_CLIENT_EPILOG,
    )
    add.add_argument("x", type=_finite_float, metavar="X", help="goal x, m")
    add.add_argument("y", type=_finite_float, metavar="Y", help="goal y, m")
    add.add_argument("--priority", type=int, help="-1000..1000, higher is served first (default 0)")
    add.add_argument(
        "--key", help="idempotency key: a second add with the same key returns the first task"
    )
    _add_client(add)
    listing = actions.add_parser("list", help="list the queue's tasks", epilog=_CLIENT_EPILOG)
    listing.add_argument("--status", choices=_TASK_STATES, help="only tasks in this state")
    _add_client(listing)
    cancel = actions.add_parser(
        "cancel", help="cancel a pending or active task", epilog=_CLIENT_EPILOG
    )
    cancel.add_argument("id", type=int, metavar="ID", help="the task's id")
    _add_client(cancel)

    map_command = commands.add_parser("map", help="the daemon's merged map")
    map_actions = map_command.add_subparsers(dest="map_action", required=True, metavar="ACTION")
    save = map_actions.add_parser(
        "save",
        help="write the merged map as map_server YAML + PGM",
        description="The daemon writes map.yaml and map.pgm into DIR (created if missing); "
        "a relative DIR is taken from the current directory.",
        epilog=_CLIENT_EPILOG,
    )
    save.add_argument("directory", type=Path, metavar="DIR", help="output directory")
    _add_client(save)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="fleetd",
        description="Fleet manager for multi-robot exploration and task navigation (PyBullet).",
    )
    parser.add_argument("--version", action="version", version=f"fleetd {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    explore = commands.add_parser(
        "explore", help="explore a world headless until the map is complete"
    )
    explore.add_argument(
        "--world", help="built-in world (office, maze, warehouse, cave) or map YAML"
    )
    explore.add_argument("--robots", type=int, help="number of robots (1..16)")
    explore.add_argument("--seed", type=int, help="seed of the world generator and the simulation")
    _add_plugins(explore)
    explore.add_argument(
        "--until-coverage", type=float, help="stop at this coverage fraction (0..1)"
    )
    explore.add_argument("--max-sim-time", type=float, help="stop after this many sim seconds")
    explore.add_argument("--out", help="output directory (map.yaml, map.pgm, coverage.csv)")
    _add_common(explore)

    serve = commands.add_parser(
        "serve", help="queue the tasks of a CSV file and serve them with the fleet, headless"
    )
    serve.add_argument(
        "--tasks", type=Path, required=True, help="CSV with a header row x,y[,priority]"
    )
    serve.add_argument(
        "--explore-first",
        action="store_true",
        help="explore until the map is complete before serving (default: serve at once)",
    )
    _add_fleet(serve)
    _add_plugins(serve)
    serve.add_argument("--max-sim-time", type=float, help="stop after this many sim seconds")
    _add_common(serve)

    run = commands.add_parser(
        "run",
        help="run the fleet as a daemon serving tasks on its control socket, in the terminal UI",
        description="Explore, then serve the tasks sent to the control socket, until stopped. "
        "With the terminal UI (the default) the simulation is paced to the wall clock (--fast: "
        "as fast as the machine allows) and the log goes to fleetd.log in run.state_dir; "
        "--headless logs to stderr and stops on SIGTERM or SIGINT, SIGHUP reloads the config.",
    )
    run.add_argument(
        "--headless", action="store_true", help="no terminal UI: a daemon logging to stderr"
    )
    run.add_argument(
        "--fast",
        action="store_true",
        help="with the terminal UI: simulate as fast as possible, not in real time",
    )
    _add_fleet(run)
    _add_plugins(run)
    run.add_argument("--socket", help="control socket path (default: run.socket)")
    _add_common(run)

    _add_client_commands(commands)

    tui = commands.add_parser(
        "tui", help="attach the terminal UI to a running daemon", epilog=_CLIENT_EPILOG
    )
    _add_client(tui)

    plugins = commands.add_parser(
        "plugins",
        help="list every plugin role and its plugins",
        description="With a daemon answering on the socket, list the plugins it has installed "
        "and mark the ones it runs with (--json: its plugins.list result, "
        '{"installed": {role: [name]}, "selected": {role: name}}). With no daemon there, say so '
        "on stderr and list the plugins installed in this environment, marking the ones the "
        'configuration selects (--json: {role: [{"name", "source", "selected"}]}). --local '
        "always lists this environment's plugins.",
    )
    plugins.add_argument(
        "--local",
        action="store_true",
        help="list this environment's plugins; do not ask a daemon",
    )
    _add_client(plugins)
    return parser


def setup_logging(verbosity: int) -> None:
    """One logging setup for the process: stderr; warnings, -v info, -vv debug."""
    level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbosity, 2)]
    logging.basicConfig(
        level=level, stream=sys.stderr, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )


def resolve_config(args: argparse.Namespace) -> FleetConfig:
    """Load the config file (if any) and apply --set and the command's flags."""
    from fleetd.config import load_config, parse_overrides

    config = load_config(args.config)
    overrides: dict[str, Any] = parse_overrides(args.overrides)
    for flag, key in _EXPLORE_FLAGS.items():
        value = getattr(args, flag, None)
        if value is not None:
            overrides[key] = value
    seed = getattr(args, "seed", None)
    if seed is not None:
        overrides["world.seed"] = seed
        overrides["sim.seed"] = seed
    return config.with_overrides(overrides, source="command line")


def _dispatch(args: argparse.Namespace) -> int:
    from fleetd.config import ConfigError
    from fleetd.core.tasks.task_file import TaskFileError
    from fleetd.core.world.errors import WorldError
    from fleetd.plugins.manager import PluginError, PluginManager
    from fleetd.store.errors import StoreError

    try:
        config = resolve_config(args)
        if args.command == "tui":
            return _attach_tui(config)
        if args.command in _CLIENT_COMMANDS or (args.command == "plugins" and not args.local):
            return _run_client(args, config)
        if args.command == "plugins":
            return _local_plugins(config, as_json=args.json)
        plugins = PluginManager()
        plugins.load()
        plugins.validate_selection(config)
        if args.command == "run":
            from fleetd.commands.run import run_daemon, run_with_tui

            def reload() -> FleetConfig:
                return resolve_config(args)

            if args.headless:
                return run_daemon(config, plugins, reload_config=reload)
            return run_with_tui(config, plugins, reload_config=reload, fast=args.fast)
        if args.command == "serve":
            from fleetd.commands.serve import run_serve

            return run_serve(
                config,
                plugins,
                tasks_file=args.tasks,
                explore_first=args.explore_first,
                as_json=args.json,
            )
        from fleetd.commands.explore import run_explore

        return run_explore(config, plugins, as_json=args.json)
    except (ConfigError, PluginError, WorldError, TaskFileError, StoreError) as error:
        raise UsageError(str(error)) from error


_CLIENT_COMMANDS = frozenset({"status", "task", "map"})


def _attach_tui(config: FleetConfig) -> int:
    """``fleetd tui``: the terminal UI on a running daemon (exit 3 when none is running)."""
    from fleetd.api.socket_path import socket_path
    from fleetd.commands.remote import START_HINT

    socket = socket_path(config)
    if not socket.exists():
        sys.stderr.write(f"fleetd: error: no fleetd daemon at {socket}; {START_HINT}\n")
        return EXIT_DAEMON_NOT_RUNNING
    from fleetd.commands.run import log_to_file
    from tui.app import run_tui

    log_to_file(Path(config.run.state_dir).expanduser() / "fleetd-tui.log")
    return run_tui(socket)


def _run_client(args: argparse.Namespace, config: FleetConfig) -> int:
    """A request to the daemon at the configured socket; its failures as exit codes."""
    from fleetd.api.socket_path import socket_path
    from fleetd.commands.remote import ClientError, DaemonUnreachable, RequestRejected

    try:
        return _client_command(args, config, socket_path(config))
    except RequestRejected as error:
        raise UsageError(str(error)) from error
    except DaemonUnreachable as error:
        sys.stderr.write(f"fleetd: error: {error}\n")
        return EXIT_DAEMON_NOT_RUNNING
    except ClientError as error:
        sys.stderr.write(f"fleetd: error: {error}\n")
        return EXIT_FAILURE


def _client_command(args: argparse.Namespace, config: FleetConfig, socket: Path) -> int:
    from fleetd.commands import client

    as_json = args.json
    if args.command == "status":
        return client.run_status(socket, as_json=as_json)
    if args.command == "map":
        return client.run_map_save(socket, args.directory, as_json=as_json)
    if args.command == "plugins":
        return client.run_daemon_plugins(
            socket, as_json=as_json, list_local=lambda: _local_plugins(config, as_json=as_json)
        )
    if args.task_action == "add":
        return client.run_task_add(
            socket, args.x, args.y, priority=args.priority, key=args.key, as_json=as_json
        )
    if args.task_action == "list":
        return client.run_task_list(socket, status=args.status, as_json=as_json)
    return client.run_task_cancel(socket, args.id, as_json=as_json)


def _local_plugins(config: FleetConfig, *, as_json: bool) -> int:
    from fleetd.commands.plugins import run_plugins
    from fleetd.plugins.manager import PluginManager

    plugins = PluginManager()
    plugins.load()
    return run_plugins(config, plugins, as_json=as_json)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fleetd`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging(args.verbose)
    try:
        return _dispatch(args)
    except UsageError as error:
        sys.stderr.write(f"fleetd: error: {error}\n")
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover - python -m fleetd.cli
    sys.exit(main())
