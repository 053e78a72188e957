"""The client commands against a real daemon: status, tasks, map save, plugins, exit codes.

One daemon (a subprocess on a real socket and a real SQLite queue) serves the whole module;
the CLI runs in-process through ``fleetd.cli.main`` and, for the exit codes end to end, as
``python -m fleetd``.
"""

from __future__ import annotations

import asyncio
import json
import re
import socket
import subprocess
import sys
import time

import pytest

from fleetd.api.client import FleetClient, RemoteError
from fleetd.api.map_codec import decode_map
from fleetd.cli import main
from fleetd.commands.tables import format_status, format_tasks
from fleetd.core.world.mapio import (
    SAVED_FREE_THRESH,
    SAVED_OCCUPIED_THRESH,
    load_map,
    read_map_yaml,
)
from tests.support.daemon_process import ENV, ROOT, running_daemon

pytestmark = pytest.mark.slow

NOT_RUNNING = 3
FREE_GOAL = (-1.5, 2.0)
"""A free cell of the 8 m office of seed 1, 0.6 m from the nearest wall."""


def _call(path, method, **params):
    async def call():
        async with await FleetClient.connect(path) as client:
            return await client.call(method, **params)

    return asyncio.run(call())


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    # paced to the wall clock, so a queued task stays queued for the few calls a test makes
    directory = tmp_path_factory.mktemp("fleet")
    with running_daemon(directory, robots=2, settings=["sim.realtime=true"]) as process:
        deadline = time.monotonic() + 60.0
        # a map with free and occupied cells as map_saver writes them: a first scan leaves the
        # free cells at p = 0.4, so the merged map needs the scans of the next map update
        while not _has_free_and_occupied_cells(process.socket):
            assert time.monotonic() < deadline, "the fleet did not map free and occupied cells"
            time.sleep(0.2)
        yield process


def _has_free_and_occupied_cells(path) -> bool:
    try:
        message = _call(path, "map.get")
    except RemoteError as error:  # before the first scan
        assert "no map yet" in str(error), error
        return False
    occupancy, _ = decode_map(message)
    known = occupancy[occupancy >= 0]
    free = (known < 100 * SAVED_FREE_THRESH).any()
    return bool(free and (known > 100 * SAVED_OCCUPIED_THRESH).any())


def fleetd(*args):
    """``python -m fleetd ARGS`` as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "fleetd", *args],
        cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip


def run(capsys, *args):
    """``fleetd ARGS`` in this process: exit code, stdout, stderr."""
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def labelled(text):
    """``label  value`` lines as a dict (labels may hold one space)."""
    return dict(re.match(r"(\S+(?: \S+)?)\s{2,}(.*)", line).groups() for line in text.splitlines())


# -- status ---------------------------------------------------------------------------------


def test_status_json_is_the_daemons_status_object(daemon, capsys):
    code, out, err = run(capsys, "status", "--json", "--socket", str(daemon.socket))
    assert code == 0, err
    status = json.loads(out)
    assert status["protocol"] == 1 and status["robots"] == 2
    assert status["robots_online"] == 2
    assert status["phase"] in ("exploring", "serving", "complete", "timed_out")
    assert status["exploration"] in ("running", "paused", "complete")
    assert set(status["queue"]) == {"pending", "active", "succeeded", "failed", "canceled"}
    assert status["sim_time_s"] >= 1.0 and 0.0 < status["real_time_factor"] < 5.0


def test_status_human_is_an_aligned_table(daemon, capsys):
    code, out, err = run(capsys, "status", "--socket", str(daemon.socket))
    assert code == 0, err
    rows = labelled(out)
    assert list(rows)[:7] == [
        "sim time", "RTF", "phase", "exploration", "coverage", "robots", "queue",
    ]  # fmt: skip
    assert re.fullmatch(r"\d+\.\d s", rows["sim time"])
    assert re.fullmatch(r"x\d+\.\d\d", rows["RTF"])
    assert rows["phase"] in ("exploring", "serving", "complete", "timed_out")
    assert re.fullmatch(r"\d+\.\d %", rows["coverage"]) and rows["coverage"] != "0.0 %"
    assert rows["robots"] == "2/2 online"
    assert re.fullmatch(
        r"\d+ pending, \d+ active, \d+ succeeded, \d+ failed, \d+ canceled", rows["queue"]
    )
    # the values are aligned in one column
    assert (
        len(
            {line.index(value) for line, value in zip(out.splitlines(), rows.values(), strict=True)}
        )
        == 1
    )


def test_the_socket_comes_from_the_config_file(daemon, capsys, tmp_path):
    config = tmp_path / "fleetd.toml"
    config.write_text(f'[run]\nsocket = "{daemon.socket}"\n', encoding="utf-8")
    code, out, err = run(capsys, "status", "--json", "--config", str(config))
    assert code == 0, err
    assert json.loads(out)["robots"] == 2


# -- tasks ----------------------------------------------------------------------------------


def test_a_task_added_is_listed_and_can_be_canceled(daemon, capsys):
    sock = str(daemon.socket)
    code, out, err = run(
        capsys, "task", "add", "-1.5", "2", "--priority", "7", "--json", "--socket", sock
    )
    assert code == 0, err
    task = json.loads(out)
    assert (task["x"], task["y"], task["priority"]) == (-1.5, 2.0, 7)
    assert task["status"] == "pending"

    code, out, err = run(capsys, "task", "list", "--socket", sock)
    assert code == 0, err
    header, *lines = out.splitlines()
    assert header.split() == [
        "id",
        "goal",
        "status",
        "priority",
        "robot",
        "attempts",
        "age",
        "error",
    ]
    (row,) = [line for line in lines if line.split()[0] == str(task["id"])]
    assert "(-1.50, 2.00)" in row
    cells = row.replace("(-1.50, 2.00)", "goal").split()
    assert cells[2] in ("pending", "active") and cells[3] == "7"
    assert re.fullmatch(r"\d+s|\d+m\d\ds", cells[6]), row
    assert cells[7] == "-"

    code, out, err = run(capsys, "task", "cancel", str(task["id"]), "--socket", sock)
    assert code == 0, err
    assert out.startswith(f"task {task['id']} canceled: goal (-1.50, 2.00), priority 7")
    code, out, err = run(capsys, "task", "list", "--status", "canceled", "--json", "--socket", sock)
    assert code == 0, err
    assert task["id"] in [listed["id"] for listed in json.loads(out)]
    code, out, err = run(capsys, "task", "list", "--status", "pending", "--json", "--socket", sock)
    assert task["id"] not in [listed["id"] for listed in json.loads(out)]


def test_a_goal_outside_the_world_is_a_usage_error_naming_the_goal(daemon, capsys):
    code, out, err = run(capsys, "task", "add", "50", "0", "--socket", str(daemon.socket))
    assert code == 2
    assert out == ""
    assert err.startswith("fleetd: error: goal: (50.000, 0.000) lies outside the map")


def test_a_priority_out_of_range_is_a_usage_error_naming_the_field(daemon, capsys):
    code, _, err = run(
        capsys, "task", "add", "1", "1", "--priority", "5000", "--socket", str(daemon.socket)
    )
    assert code == 2
    assert err.startswith("fleetd: error: ") and "'priority'" in err and "1000" in err


def test_canceling_an_unknown_task_is_a_usage_error(daemon, capsys):
    code, _, err = run(capsys, "task", "cancel", "99999", "--socket", str(daemon.socket))
    assert code == 2
    assert err.strip() == "fleetd: error: task 99999: no such task in the queue (params.id)"


@pytest.mark.parametrize(
    "args",
    [
        ["task", "add", "1"],
        ["task", "add", "one", "2"],
        ["task", "add", "nan", "2"],
        ["task", "add", "1", "2", "--priority", "high"],
        ["task", "cancel", "first"],
        ["task", "list", "--status", "lost"],
        ["task"],
        ["map", "save"],
    ],
)
def test_bad_arguments_exit_2_before_any_request(args, capsys):
    with pytest.raises(SystemExit) as exited:
        main(args)
    assert exited.value.code == 2
    assert "error:" in capsys.readouterr().err


# -- no daemon ------------------------------------------------------------------------------

CLIENT_COMMANDS = [
    ["status"], ["task", "list"], ["task", "add", "1", "1"], ["task", "cancel", "1"], ["tui"]
]  # fmt: skip


@pytest.mark.parametrize("command", CLIENT_COMMANDS)
def test_no_socket_file_is_exit_3_naming_the_path(command, capsys, tmp_path):
    missing = tmp_path / "nobody" / "fleetd.sock"
    code, out, err = run(capsys, *command, "--socket", str(missing))
    assert code == NOT_RUNNING
    assert out == ""
    assert err.startswith(f"fleetd: error: no fleetd daemon at {missing}")
    assert "fleetd run" in err


def test_a_stale_socket_file_is_exit_3_naming_the_path(capsys, tmp_path):
    stale = tmp_path / "stale.sock"
    listener = socket.socket(socket.AF_UNIX)
    listener.bind(str(stale))  # bound, never listening, and closed: the file stays behind
    listener.close()
    assert stale.exists()
    code, _, err = run(capsys, "map", "save", str(tmp_path / "out"), "--socket", str(stale))
    assert code == NOT_RUNNING
    assert f"no fleetd daemon at {stale} (Connection refused)" in err
    assert "fleetd run" in err


def test_without_a_socket_option_the_client_looks_in_the_runtime_dir(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))
    code, _, err = run(capsys, "status")
    assert code == NOT_RUNNING
    assert f"no fleetd daemon at {tmp_path / 'fleetd' / 'fleetd.sock'}" in err


# -- map ------------------------------------------------------------------------------------


def test_map_save_writes_a_loadable_map_server_pair_in_the_users_directory(
    daemon, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # a relative DIR is the user's, not the daemon's working dir
    code, out, err = run(capsys, "map", "save", "saved", "--json", "--socket", str(daemon.socket))
    assert code == 0, err
    saved = json.loads(out)
    assert saved == {
        "yaml": str(tmp_path / "saved" / "map.yaml"),
        "pgm": str(tmp_path / "saved" / "map.pgm"),
    }
    live = _call(daemon.socket, "map.get")
    assert read_map_yaml(saved["yaml"]).resolution == live["resolution"]
    grid = load_map(saved["yaml"])
    assert grid.occupancy.shape == (live["height"], live["width"])
    assert (grid.occupancy == 0).any(), "no free pixels"
    assert (grid.occupancy == 100).any(), "no occupied pixels"

    code, out, err = run(
        capsys, "map", "save", str(tmp_path / "again"), "--socket", str(daemon.socket)
    )
    assert code == 0, err
    assert out.strip() == f"map saved: {tmp_path}/again/map.yaml and {tmp_path}/again/map.pgm"


# -- plugins --------------------------------------------------------------------------------


def test_plugins_with_a_daemon_show_what_it_installed_and_selected(daemon, capsys):
    code, out, err = run(capsys, "plugins", "--json", "--socket", str(daemon.socket))
    assert code == 0, err
    listing = json.loads(out)
    assert "astar" in listing["installed"]["planner"]
    assert {"hungarian", "greedy"} <= set(listing["installed"]["allocator"])
    assert listing["selected"]["planner"] == "astar"
    assert set(listing["selected"]) <= set(listing["installed"]), "selected roles not installed"
    code, out, err = run(capsys, "plugins", "--socket", str(daemon.socket))
    assert code == 0, err
    assert out.startswith(f"plugins of the daemon at {daemon.socket}:\n")
    assert "  * astar\n" in out and "(* = selected by the daemon)" in out


def test_plugins_without_a_daemon_list_the_installed_ones_and_say_so(capsys, tmp_path):
    missing = tmp_path / "fleetd.sock"
    code, out, err = run(capsys, "plugins", "--json", "--socket", str(missing))
    assert code == 0, err
    listing = json.loads(out)
    assert [entry["name"] for entry in listing["planner"] if entry["selected"]] == ["astar"]
    assert f"no fleetd daemon at {missing}" in err and "listing the plugins installed here" in err


def test_plugins_local_never_asks_the_daemon(daemon, capsys):
    code, out, err = run(capsys, "plugins", "--local", "--socket", str(daemon.socket))
    assert code == 0, err
    assert "plugins of the daemon" not in out and "(* = selected by the configuration)" in out
    assert err == ""


# -- end to end -----------------------------------------------------------------------------


def test_exit_codes_of_a_real_process(daemon, tmp_path):
    sock = str(daemon.socket)
    added = fleetd("task", "add", *map(str, FREE_GOAL), "--json", "--socket", sock)
    assert added.returncode == 0, added.stderr
    task = json.loads(added.stdout)
    assert (task["x"], task["y"]) == FREE_GOAL
    refused = fleetd("task", "cancel", "99999", "--socket", sock)
    assert refused.returncode == 2
    assert "fleetd: error: task 99999: no such task in the queue" in refused.stderr
    missing = tmp_path / "fleetd.sock"
    absent = fleetd("status", "--socket", str(missing))
    assert absent.returncode == NOT_RUNNING
    assert f"fleetd: error: no fleetd daemon at {missing}" in absent.stderr
    assert absent.stdout == ""
    usage = fleetd("task", "add", "1")
    assert usage.returncode == 2
    assert "the following arguments are required: Y" in usage.stderr


# -- formatting -----------------------------------------------------------------------------


def test_an_older_daemons_status_shows_dashes_for_what_it_does_not_send():
    rows = labelled(format_status({"protocol": 1, "sim_time_s": 3.0, "robots": 2}))
    assert rows["sim time"] == "3.0 s"
    assert rows["RTF"] == rows["coverage"] == rows["queue"] == rows["selected"] == "-"
    assert rows["robots"] == "-/2 online"
    assert "loop stall" not in rows


def test_task_rows_show_age_and_only_real_errors():
    tasks = [
        {"id": 1, "x": 1.0, "y": -2.0, "status": "succeeded", "priority": 0, "bot": "bot0",
         "attempts": 0, "age_s": 42.4, "error_code": 0,
         "message": "goal reached"},
        {"id": 12, "x": -1.5, "y": 2.0, "status": "failed", "priority": -5, "bot": None,
         "attempts": 3, "age_s": 7500.0, "error_code": 105,
         "message": "no path"},
        {"id": 13, "x": 0.0, "y": 0.0, "status": "pending", "priority": 0, "bot": None,
         "attempts": 0, "error_code": 0, "message": ""},
    ]  # fmt: skip
    assert format_tasks(tasks).splitlines() == [
        "id  goal           status     priority  robot  attempts    age  error",
        " 1  (1.00, -2.00)  succeeded         0  bot0          0    42s  -",
        "12  (-1.50, 2.00)  failed           -5  -             3  2h05m  105 no path",
        "13  (0.00, 0.00)   pending           0  -             0      -  -",
    ]
    assert format_tasks([]) == "no tasks"
