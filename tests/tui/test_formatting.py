"""How the TUI writes sim time, poses and ages."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import pytest

from tui.formatting import age_text, point_text, pose_text, queue_text, sim_clock


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(0.0, "0:00.0"), (65.24, "1:05.2"), (59.96, "1:00.0"), (3725.0, "1:02:05.0"), (-3, "0:00.0")],
)
def test_sim_clock(seconds, text):
    assert sim_clock(seconds) == text


def test_pose_and_point_text():
    assert pose_text({"x": 1.234, "y": -3.4, "theta": math.pi / 2}) == "1.2, -3.4 90°"
    assert point_text(1.0, -2.345) == "(1.00, -2.35)"


def test_age_text_counts_from_an_iso_time():
    now = datetime(2025, 1, 1, 12, 0, 0, tzinfo=UTC)
    assert age_text("2025-01-01T11:59:18+00:00", now) == "42 s"
    assert age_text("2025-01-01T11:55:00+00:00", now) == "5 min"
    assert age_text("2025-01-01T09:00:00", now) == "3 h"  # naive means UTC
    assert age_text("yesterday", now) == "?"
    assert age_text(None, now) == "?"


def test_queue_text_defaults_missing_counts_to_zero():
    assert queue_text({"pending": 3}) == "3 pending, 0 active"
    assert queue_text(None) == "0 pending, 0 active"
