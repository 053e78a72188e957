"""The fleetd command line, run as a user runs it: a real process, real exit codes and output."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from fleetd.cli import build_parser, resolve_config
from fleetd.core.world.mapio import load_map


def fleetd(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "fleetd", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
        check=False,
    )


def test_plugins_lists_every_role_and_marks_the_selection():
    result = fleetd("plugins", "--json")
    assert result.returncode == 0, result.stderr
    listing = json.loads(result.stdout)
    assert set(listing) == {"exploration", "planner", "merger", "allocator", "smoother"}
    names = {role: {entry["name"] for entry in entries} for role, entries in listing.items()}
    assert {"frontier"} <= names["exploration"]
    assert {"astar"} <= names["planner"]
    assert {"hungarian", "greedy"} <= names["allocator"]
    selected = {
        role: [e["name"] for e in entries if e["selected"]] for role, entries in listing.items()
    }
    assert selected == {
        "exploration": ["frontier"],
        "planner": ["astar"],
        "merger": ["logodds"],
        "allocator": ["hungarian"],
        "smoother": ["bspline"],
    }


@pytest.mark.parametrize("command", [["explore"], ["serve", "--tasks", "t.csv"], ["run"]])
def test_every_fleet_command_chooses_the_plugins_by_flag(command):
    plugins = ["--strategy", "rrtstar", "--planner", "ompl"]
    plugins += ["--merger", "overlap", "--allocator", "greedy"]
    args = build_parser().parse_args([*command, *plugins])
    config = resolve_config(args)
    assert config.exploration.strategy == "rrtstar"
    assert config.planning.planner == "ompl"
    assert config.merging.merger == "overlap"
    assert config.allocation.allocator == "greedy"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--planner", "nope"], "planning.planner = 'nope' is not installed; installed: astar"),
        (["--set", "exploration.stratgy=x"], "did you mean 'strategy'?"),
        (["--world", "atlantis"], "unknown world 'atlantis'"),
        (["--world", "missing.yaml"], "missing.yaml"),
        (["--robots", "40"], "robots.count"),
        (["--set", "world.size_m=6"], "world.size_m for a office world must be >= 8.0 m"),
    ],
)
def test_bad_input_exits_2_with_one_clear_line(args, expected):
    result = fleetd("explore", *args)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.startswith("fleetd: error:")]
    assert len(lines) == 1, result.stderr
    assert expected in lines[0]


def test_toml_syntax_error_names_file_line_and_column(tmp_path):
    config = tmp_path / "fleetd.toml"
    config.write_text("[robots]\ncount = = 2\n", encoding="utf-8")
    result = fleetd("explore", "--config", str(config))
    assert result.returncode == 2
    assert f"{config}:2:" in result.stderr


@pytest.mark.slow
def test_explore_json_summary_and_outputs(tmp_path):
    out = tmp_path / "out"
    result = fleetd(
        "explore",
        "--world", "maze",
        "--set", "world.size_m=6",
        "--robots", "1",
        "--seed", "0",
        "--max-sim-time", "600",
        "--out", str(out),
        "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    for key in ("coverage", "t90_s", "t99_s", "sim_time_s", "wall_time_s", "real_time_factor",
                "path_length_m", "collisions", "complete"):  # fmt: skip
        assert key in summary
    assert summary["complete"] is True
    assert summary["coverage"] >= 0.99
    assert summary["collisions"] == 0
    assert summary["t90_s"] <= summary["t99_s"] <= summary["sim_time_s"]
    assert len(summary["path_length_m"]) == 1 and summary["path_length_m"][0] > 1.0
    saved = load_map(out / "map.yaml")
    assert (saved.occupancy == 0).sum() > 1000 and (saved.occupancy == 100).sum() > 100
    lines = (out / "coverage.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == "sim_time_s,coverage"
    assert float(lines[-1].split(",")[1]) == pytest.approx(summary["coverage"], abs=1e-5)


@pytest.mark.slow
def test_serve_json_reports_every_row_and_the_database_agrees(tmp_path):
    tasks = tmp_path / "tasks.csv"
    # two goals well clear of the 10 m office's walls, a malformed row and a goal off the map
    tasks.write_text("x,y,priority\n0.0,0.0,0\n-1.5,3.0,1\nfar,1.0,0\n40.0,0.0,0\n")
    database = tmp_path / "state" / "tasks.db"
    result = fleetd(
        "serve",
        "--tasks", str(tasks),
        "--robots", "2",
        "--set", "world.size_m=10",
        "--database", str(database),
        "--max-sim-time", "400",
        "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    statuses = [(task["line"], task["status"]) for task in summary["tasks"]]
    assert statuses == [(2, "succeeded"), (3, "succeeded"), (4, "rejected"), (5, "rejected")]
    assert summary["tasks"][3]["error_code"] == 304
    assert "x is not a number" in summary["tasks"][2]["message"]
    assert summary["success_rate"] == 1.0 and summary["collisions"] == 0
    assert summary["makespan_s"] > 0 and summary["total_distance_m"] > 0
    for task in summary["tasks"][:2]:
        assert task["bot"] in ("bot0", "bot1") and task["wait_s"] >= 0 and task["travel_s"] > 0
    with sqlite3.connect(database) as db:
        rows = db.execute("SELECT id, status, bot FROM Completed ORDER BY id").fetchall()
    assert rows == [(task["id"], "succeeded", task["bot"]) for task in summary["tasks"][:2]]


def test_serve_without_a_task_file_header_exits_2(tmp_path):
    tasks = tmp_path / "tasks.csv"
    tasks.write_text("1.0,2.0\n")
    result = fleetd("serve", "--tasks", str(tasks), "--database", str(tmp_path / "t.db"))
    assert result.returncode == 2
    assert "header with columns x,y" in result.stderr
