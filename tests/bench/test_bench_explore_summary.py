"""bench/bench_explore.py's summary: per-seed ratios, their medians, the allocator-only mode."""

from __future__ import annotations

import math

import pytest

from tests.support.bench_scripts import load_bench_script

bench = load_bench_script("bench_explore.py")


def run(seed: int, robots: int, allocator: str, t99: float | None) -> dict:
    """A row as run_one returns it, with what the summary reads."""
    return {
        "seed": seed,
        "robots": robots,
        "allocator": allocator,
        "key": f"{robots}x{allocator}",
        "phase": "complete",
        "coverage": 1.0 if t99 is not None else 0.95,
        "t50_s": None if t99 is None else 0.5 * t99,
        "t90_s": None if t99 is None else 0.8 * t99,
        "t99_s": t99,
        "sim_time_s": 2000.0 if t99 is None else t99 + 10.0,
        "wall_time_s": 100.0,
        "real_time_factor": 10.0,
        "collisions": 0,
        "path_length_total_m": 100.0,
        "overlap_rate": 0.5,
        "coverage_std": 0.01,
        "goals_failed": 0,
        "goal_failures": {},
        "bound": {"bound_s": 100.0, "sweep_s": 80.0, "travel_s": 100.0, "unreached_cells": 0},
    }


def test_allocators_alone_are_compared_without_speed_ups():
    rows = [
        run(0, 4, "hungarian", 400.0),
        run(0, 4, "nearest", 500.0),
        run(1, 4, "hungarian", 500.0),
        run(1, 4, "nearest", 550.0),
        run(2, 4, "hungarian", 450.0),
        run(2, 4, "nearest", 450.0),
    ]
    summary = bench.summarize_runs(rows, [4], "hungarian", "nearest", 4)
    medians = summary["medians"]
    assert not [key for key in medians if key.startswith("speedup")]
    assert medians["allocator_ratio"] == pytest.approx(1.1)  # of 1.25, 1.1, 1.0
    assert medians["allocator_ratio_of_medians"] == pytest.approx(500.0 / 450.0)
    assert [entry["allocator_ratio"] for entry in summary["per_seed"]] == pytest.approx(
        [1.25, 1.1, 1.0]
    )
    bench.print_summary(summary, [4], "hungarian", "nearest", 4)  # prints without speed-ups


def test_speed_ups_are_per_seed_and_a_run_that_never_got_there_is_infinitely_slow():
    rows = [
        run(0, 1, "hungarian", 1600.0),
        run(0, 4, "hungarian", 400.0),
        run(0, 4, "nearest", None),
        run(1, 1, "hungarian", 1500.0),
        run(1, 4, "hungarian", 500.0),
        run(1, 4, "nearest", 600.0),
    ]
    summary = bench.summarize_runs(rows, [1, 4], "hungarian", "nearest", 4)
    per_seed = summary["per_seed"]
    assert [entry["speedup_4"] for entry in per_seed] == pytest.approx([4.0, 3.0])
    assert summary["medians"]["speedup_4"] == pytest.approx(3.5)
    assert math.isinf(per_seed[0]["allocator_ratio"])
    assert per_seed[1]["allocator_ratio"] == pytest.approx(1.2)
    assert [a["seed"] for a in summary["anomalies"]] == [0]


def test_fleets_are_measured_against_their_seeds_route_split():
    rows = []
    for seed, (one, hung, near, split4) in enumerate(
        [(1600.0, 400.0, 500.0, 420.0), (1500.0, 450.0, None, 400.0)]
    ):
        single = run(seed, 1, "hungarian", one)
        single["route_split"] = {"length_m": 300.0, "speed_mps": 0.2, "makespan_s": {"4": split4}}
        rows += [single, run(seed, 4, "hungarian", hung), run(seed, 4, "nearest", near)]
    summary = bench.summarize_runs(rows, [1, 4], "hungarian", "nearest", 4)
    configurations = summary["configurations"]
    assert configurations["1xhungarian"]["median_t99_over_split"] is None
    assert configurations["4xhungarian"]["median_t99_over_split"] == pytest.approx(
        (400.0 / 420.0 + 450.0 / 400.0) / 2
    )
    per_seed = summary["per_seed"]
    assert [entry["split_4"] for entry in per_seed] == [420.0, 400.0]
    # the target asks hungarian for T99(nearest) / 1.25; a nearest that never got there asks
    # nothing measurable
    assert per_seed[0]["target_over_split"] == pytest.approx(500.0 / 1.25 / 420.0)
    assert math.isinf(per_seed[1]["target_over_split"])
    assert summary["medians"]["target_over_split"] == math.inf
    bench.print_summary(summary, [1, 4], "hungarian", "nearest", 4)


def test_without_a_one_robot_run_there_is_no_route_split():
    rows = [run(0, 4, "hungarian", 400.0), run(0, 4, "nearest", 500.0)]
    summary = bench.summarize_runs(rows, [4], "hungarian", "nearest", 4)
    assert summary["configurations"]["4xhungarian"]["median_t99_over_split"] is None
    assert summary["per_seed"][0]["split_4"] is None
    assert summary["medians"]["target_over_split"] is None


def test_the_allocators_are_compared_on_each_half_of_the_map():
    rows = [run(0, 4, "hungarian", 400.0), run(0, 4, "nearest", 500.0)]
    rows[0]["t50_s"], rows[1]["t50_s"] = 200.0, 210.0  # the first half alike,
    rows += [run(1, 4, "hungarian", 450.0), run(1, 4, "nearest", None)]  # nearest never done
    rows[2]["t50_s"], rows[3]["t50_s"] = 220.0, 230.0
    rows += [run(2, 4, "hungarian", 450.0), run(2, 4, "nearest", 500.0)]
    rows[5]["t50_s"] = None  # nor half done: its second half is no time at all
    summary = bench.summarize_runs(rows, [4], "hungarian", "nearest", 4)
    first, second, third = summary["per_seed"]
    assert first["allocator_ratio_t50"] == pytest.approx(210.0 / 200.0)
    assert first["allocator_ratio_second_half"] == pytest.approx(290.0 / 200.0)  # the rest not
    assert math.isinf(second["allocator_ratio_second_half"])
    assert math.isinf(third["allocator_ratio_t50"])
    assert third["allocator_ratio_second_half"] is None
    assert summary["medians"]["allocator_ratio_second_half"] == math.inf
    bench.print_summary(summary, [4], "hungarian", "nearest", 4)


def test_rows_without_t50_leave_the_halves_out():
    rows = [run(0, 4, "hungarian", 400.0), run(0, 4, "nearest", 500.0)]
    for row in rows:
        del row["t50_s"]  # a results file written before the benchmark recorded T50
    summary = bench.summarize_runs(rows, [4], "hungarian", "nearest", 4)
    assert summary["per_seed"][0]["allocator_ratio_second_half"] is None
    assert summary["medians"]["allocator_ratio"] == pytest.approx(1.25)
