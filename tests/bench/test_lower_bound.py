"""The exploration lower bound of bench/lower_bound.py: sweep and travel terms, geodesic field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from fleetd.core.world.reachability import reachable_free_mask
from tests.support.bench_scripts import load_bench_script

lb = load_bench_script("lower_bound.py")

RES = 0.1


def _spec(height: int, width: int) -> GridSpec:
    return GridSpec(RES, 0.0, 0.0, width, height)


def _centre(spec: GridSpec, row: int, col: int) -> tuple[float, float]:
    x, y = spec.cell_to_world(row, col)
    return float(x), float(y)


def test_sweep_time_matches_the_formula_and_scales_with_fleet_size():
    # (100 - 2 pi) / (2 * 2 * 1 * 0.5)
    assert lb.sweep_time_s(100.0, 2, 1.0, 0.5) == pytest.approx((100.0 - 2 * math.pi) / 2.0)
    one = lb.sweep_time_s(500.0, 1, 3.5, 0.22)
    four = lb.sweep_time_s(500.0, 4, 3.5, 0.22)
    assert one == pytest.approx((500.0 - math.pi * 3.5**2) / (7.0 * 0.22))
    # more robots: more seen at the start and four strips at a time
    assert four < one / 4.0
    # everything within the first scans: nothing left to sweep
    assert lb.sweep_time_s(10.0, 1, 3.5, 0.22) == 0.0


def test_travel_time_subtracts_the_sensor_range_and_is_never_negative():
    assert lb.travel_time_s(10.0, 3.5, 0.22) == pytest.approx(6.5 / 0.22)
    assert lb.travel_time_s(2.0, 3.5, 0.22) == 0.0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: lb.sweep_time_s(10.0, 0, 3.5, 0.22), "robots"),
        (lambda: lb.sweep_time_s(-1.0, 1, 3.5, 0.22), "area_m2"),
        (lambda: lb.sweep_time_s(10.0, 1, 0.0, 0.22), "sensor_range_m"),
        (lambda: lb.travel_time_s(5.0, 3.5, 0.0), "speed_mps"),
        (lambda: lb.travel_time_s(float("nan"), 3.5, 0.22), "farthest_m"),
    ],
)
def test_bad_arguments_name_what_was_wrong(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_geodesic_distance_runs_around_a_wall_from_the_nearest_start():
    spec = _spec(40, 60)
    free = np.ones(spec.shape, dtype=bool)
    free[0:30, 30] = False  # a wall from the bottom edge, open at the top (rows 30..39)
    start = _centre(spec, 5, 10)
    distance_m = lb.geodesic_distance_m(free, spec, [start])
    assert distance_m[5, 10] == 0.0
    # along a free row the field is the straight-line distance
    assert distance_m[5, 20] == pytest.approx(10 * RES)
    # across the wall it goes over the top: longer than the straight line, at least the detour
    straight_m = 20 * RES
    detour_m = math.dist((10, 5), (30, 30)) * RES + math.dist((30, 30), (50, 5)) * RES
    assert distance_m[5, 50] > straight_m
    assert distance_m[5, 50] >= detour_m - 1e-9
    assert np.isinf(distance_m[~free]).all()
    # a second start behind the wall is nearer to those cells, and changes nothing near the first
    both_m = lb.geodesic_distance_m(free, spec, [start, _centre(spec, 5, 50)])
    assert both_m[5, 50] == 0.0
    assert both_m[5, 20] == pytest.approx(distance_m[5, 20])
    assert (both_m <= distance_m).all()


def test_a_long_corridor_is_bounded_by_travel_and_an_open_hall_by_sweep():
    r, v = 1.0, 0.25
    corridor_spec = _spec(10, 400)  # 1 m x 40 m
    corridor = np.ones(corridor_spec.shape, dtype=bool)
    start = _centre(corridor_spec, 5, 5)
    bound = lb.exploration_lower_bound(
        corridor, corridor, corridor_spec, [start], sensor_range_m=r, speed_mps=v
    )
    assert bound.robots == 1
    assert bound.area_m2 == pytest.approx(40.0)
    # to the far corner (row 0, col 399): 5 diagonal and 389 straight moves
    assert bound.farthest_m == pytest.approx((389 + 5 * math.sqrt(2.0)) * RES)
    assert bound.travel_s == pytest.approx((bound.farthest_m - r) / v)
    assert bound.sweep_s == pytest.approx((40.0 - math.pi) / (2 * r * v))
    assert bound.bound_s == bound.travel_s > bound.sweep_s
    assert bound.unreached_cells == 0

    hall_spec = _spec(200, 200)  # 20 m x 20 m, start in the middle
    hall = np.ones(hall_spec.shape, dtype=bool)
    starts = [_centre(hall_spec, 100, 100), _centre(hall_spec, 100, 104)]
    bound = lb.exploration_lower_bound(hall, hall, hall_spec, starts, sensor_range_m=r, speed_mps=v)
    assert bound.robots == 2
    assert bound.sweep_s == pytest.approx((400.0 - 2 * math.pi) / (2 * 2 * r * v))
    assert bound.bound_s == bound.sweep_s > bound.travel_s


def test_cells_joined_only_through_a_corner_are_left_out_of_the_travel_term():
    spec = _spec(20, 20)
    free = np.zeros(spec.shape, dtype=bool)
    free[0:10, 0:10] = True
    free[10:20, 10:20] = True  # touches the first room only at a diagonal corner
    start = _centre(spec, 2, 2)
    bound = lb.exploration_lower_bound(free, free, spec, [start], sensor_range_m=0.5, speed_mps=1.0)
    assert bound.unreached_cells == 100
    assert bound.farthest_m == pytest.approx(math.hypot(7, 7) * RES)
    assert bound.area_m2 == pytest.approx(200 * RES**2)


def test_the_bound_uses_the_coverage_reference_of_a_real_reachability_mask():
    # two rooms joined by a door, plus a sealed room the robot can never see into
    spec = _spec(60, 140)
    free = np.zeros(spec.shape, dtype=bool)
    free[1:59, 1:60] = True
    free[1:59, 62:100] = True
    free[25:35, 60:62] = True  # the door
    free[1:59, 110:139] = True  # sealed room
    start = _centre(spec, 30, 20)
    reference = reachable_free_mask(free, spec, [start], robot_radius_m=0.105, sensor_range_m=3.5)
    assert not reference[:, 110:].any()
    bound = lb.exploration_lower_bound(
        free, reference, spec, [start], sensor_range_m=3.5, speed_mps=0.22
    )
    assert bound.area_m2 == pytest.approx(reference.sum() * RES**2)
    # the farthest reference cells are the far corners of the second room: the Euclidean
    # shortest path round the door post to (9.95, 0.15) m is 8.61 m, and 8-connected moves
    # overestimate a straight line by at most 8.3 %
    assert 8.55 < bound.farthest_m < 8.61 * 1.083
    assert bound.unreached_cells == 0
    with pytest.raises(ValueError, match="reference"):
        lb.exploration_lower_bound(
            free, np.zeros_like(free), spec, [start], sensor_range_m=3.5, speed_mps=0.22
        )
