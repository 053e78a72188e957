import pytest

from fleetd.core.metrics.summary import overlap_rate


def test_robots_that_mapped_disjoint_parts_overlap_nothing_even_in_a_run_stopped_early():
    # two robots, 7 % of the world each, 14 % together: nothing was mapped twice
    assert overlap_rate([0.07, 0.07], 0.14) == pytest.approx(0.0)


def test_robots_that_all_mapped_the_same_cells_overlap_by_one_less_than_their_number():
    assert overlap_rate([0.3, 0.3, 0.3], 0.3) == pytest.approx(2.0)


def test_on_a_complete_map_it_is_the_sum_of_the_robot_coverages_less_one():
    assert overlap_rate([0.6, 0.5, 0.2], 1.0) == pytest.approx(0.3)


def test_a_half_shared_map_overlaps_by_half_whatever_the_world_size():
    # robots mapped a and b with a shared third: |a| + |b| = 4/3 of the union
    assert overlap_rate([0.2, 0.2], 0.3) == pytest.approx(1 / 3)
    assert overlap_rate([0.02, 0.02], 0.03) == pytest.approx(1 / 3)


def test_nothing_mapped_is_no_overlap():
    assert overlap_rate([], 0.0) == 0.0
    assert overlap_rate([0.0, 0.0], 0.0) == 0.0
