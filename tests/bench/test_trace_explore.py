"""bench/trace_explore.py: the PNG it writes, its statistics, and one short real run."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from tests.support.bench_scripts import load_bench_script

trace = load_bench_script("trace_explore.py")


def decode_png(data: bytes) -> np.ndarray:
    """The (H, W, 3) pixels of an unfiltered 8-bit RGB PNG, every chunk's CRC checked."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    position, chunks = 8, {}
    while position < len(data):
        (length,) = struct.unpack(">I", data[position : position + 4])
        body = data[position + 4 : position + 8 + length]
        (crc,) = struct.unpack(">I", data[position + 8 + length : position + 12 + length])
        assert zlib.crc32(body) == crc
        chunks[body[:4]] = body[4:]
        position += 12 + length
    assert set(chunks) == {b"IHDR", b"IDAT", b"IEND"}
    width, height, depth, colour_type = struct.unpack(">IIBB", chunks[b"IHDR"][:10])
    assert (depth, colour_type) == (8, 2)
    rows = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(height, -1)
    assert (rows[:, 0] == 0).all()  # filter type "none" on every row
    return rows[:, 1:].reshape(height, width, 3)


def test_png_holds_the_pixels_it_was_given():
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, size=(7, 11, 3), dtype=np.uint8)
    assert np.array_equal(decode_png(trace.png_bytes(pixels)), pixels)
    with pytest.raises(ValueError, match="RGB"):
        trace.png_bytes(np.zeros((4, 4, 4), np.uint8))


def test_settings_parse_as_json_or_text():
    assert trace.parse_setting("plugins.frontier.gain_weight=0.4") == (
        "plugins.frontier.gain_weight",
        0.4,
    )
    assert trace.parse_setting("world.name=maze") == ("world.name", "maze")
    with pytest.raises(Exception, match="key=value"):
        trace.parse_setting("gain_weight")


def sample(t: float, coverage: float, x: float, goal: list | None) -> dict:
    return {"t": t, "coverage": coverage, "robots": {"bot0": {"x": x, "y": 0.0, "goal": goal}}}


def test_robot_stats():
    samples = [
        sample(0.0, 0.1, 0.0, [5.0, 0.0]),
        sample(1.0, 0.3, 0.2, [5.0, 0.0]),
        sample(2.0, 0.6, 0.25, [5.0, 0.0]),
        sample(3.0, 0.995, 0.25, None),
    ]
    stats = trace.robot_stats(samples, top_speed_mps=0.22)["bot0"]
    assert stats["path_m"] == pytest.approx(0.25)
    assert stats["mean_speed_mps"] == pytest.approx(0.25 / 3, abs=1e-3)
    assert stats["slow_share"] == pytest.approx(2 / 3, abs=1e-3)  # 0.05 and 0 m/s
    assert stats["idle_share"] == pytest.approx(1 / 3, abs=1e-3)


def test_a_short_real_run_writes_tracks_that_move(tmp_path, capsys):
    out = tmp_path / "run"
    trace.main(["--robots", "2", "--size", "12", "--max-sim-time", "30", "--out", str(out)])
    written = json.loads(out.with_suffix(".json").read_text())
    samples = written["samples"]
    times = [s["t"] for s in samples]
    assert times == sorted(times) and times[-1] == pytest.approx(30.0, abs=0.2)
    # the milestones are the mission's; the samples (1 s apart) pass each within 2 s of it
    t25 = written["milestones"]["0.25"]
    assert t25 is not None and written["milestones"]["0.99"] is None
    first = next(s["t"] for s in samples if s["coverage"] >= 0.25)
    assert t25 - 1e-6 <= first <= t25 + 2.0
    assert samples[-1]["coverage"] > samples[0]["coverage"]
    frontiers = [point for s in samples for point in s["frontiers"]]
    assert frontiers and all(len(point) == 2 for point in frontiers)  # a 12 m world is not done
    for name in ("bot0", "bot1"):
        xy = np.array([(s["robots"][name]["x"], s["robots"][name]["y"]) for s in samples])
        assert np.hypot(*np.diff(xy, axis=0).T).sum() > 1.0  # it explored
    picture = decode_png(out.with_suffix(".png").read_bytes())
    assert picture.shape == (480, 480, 3)  # 12 m at 0.05 m/cell, 2 pixels per cell
    coloured = (picture.max(axis=2) - picture.min(axis=2)) > 60
    assert coloured.sum() > 100  # the tracks are drawn
    assert "bot1: path" in capsys.readouterr().out
