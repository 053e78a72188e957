"""bench/bench_sim.py's CPU bound: the real-time factor two processes' CPU costs allow."""

from __future__ import annotations

import pytest

from tests.support.bench_scripts import load_bench_script

bench = load_bench_script("bench_sim.py")


def test_the_busier_process_bounds_the_factor_when_cores_are_plenty():
    assert bench.core_bound(0.15, 0.05, cores=2) == pytest.approx(1.0 / 0.15)
    assert bench.core_bound(0.15, 0.05, cores=8) == pytest.approx(1.0 / 0.15)


def test_the_two_processes_share_one_core():
    assert bench.core_bound(0.15, 0.05, cores=1) == pytest.approx(1.0 / 0.2)


def test_two_balanced_processes_fill_two_cores():
    assert bench.core_bound(0.1, 0.1, cores=2) == pytest.approx(10.0)
