"""map_server YAML + image I/O: Nav2 semantics, round trips, real-format maps and errors."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from fleetd.core.world import MapFormatError, OccupancyMap, load_map, read_map_yaml, save_map

DATA = Path(__file__).resolve().parents[2] / "data" / "maps"

NAV2_KEYS = {
    "image": "map.pgm",
    "mode": "trinary",
    "resolution": "0.05",
    "origin": "[-3.2, -2.1, 0.0]",
    "negate": "0",
    "occupied_thresh": "0.65",
    "free_thresh": "0.25",
}


def write_pgm(path: Path, pixels: np.ndarray, maxval: int = 255, magic: str = "P5") -> Path:
    """Write an image (top row first) as PGM/PPM; pixels (H, W) or (H, W, 3)."""
    height, width = pixels.shape[:2]
    header = f"{magic}\n# written by the test\n{width} {height}\n{maxval}\n".encode()
    if magic in ("P2", "P3"):
        body = "\n".join(" ".join(str(v) for v in row.ravel()) for row in pixels).encode()
    elif maxval > 255:
        body = pixels.astype(">u2").tobytes()
    else:
        body = pixels.astype(np.uint8).tobytes()
    path.write_bytes(header + body)
    return path


def write_yaml(path: Path, drop: tuple[str, ...] = (), **overrides: str) -> Path:
    keys = {**NAV2_KEYS, **overrides}
    text = "".join(f"{key}: {value}\n" for key, value in keys.items() if key not in drop)
    path.write_text(text)
    return path


def load_pixels(tmp_path: Path, pixels: np.ndarray, **yaml_keys: str) -> np.ndarray:
    """Load a one-image map and return its occupancy back in image row order."""
    write_pgm(tmp_path / "map.pgm", pixels)
    return load_map(write_yaml(tmp_path / "map.yaml", **yaml_keys)).occupancy[::-1]


# ----------------------------------------------------------------------- round trip


def test_save_then_load_reproduces_the_trinary_classification(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    occupancy = rng.integers(-1, 101, size=(37, 53)).astype(np.int8)
    spec = GridSpec(0.05, -3.2, -2.1, 53, 37)
    original = OccupancyMap(occupancy, spec, origin_yaw=0.25)

    yaml_path, image_path = save_map(original, tmp_path / "saved.yaml")
    assert (yaml_path, image_path) == (tmp_path / "saved.yaml", tmp_path / "saved.pgm")
    loaded = load_map(yaml_path)

    assert loaded.spec == spec
    assert loaded.origin_yaw == 0.25
    np.testing.assert_array_equal(loaded.free_mask(), original.free_mask())
    np.testing.assert_array_equal(loaded.occupied_mask(), original.occupied_mask())
    np.testing.assert_array_equal(
        loaded.unknown_mask(), ~(original.free_mask() | original.occupied_mask())
    )
    assert set(np.unique(loaded.occupancy)) <= {-1, 0, 100}


def test_saved_files_are_what_map_saver_writes(tmp_path: Path) -> None:
    occupancy = np.array([[0, 25, 26], [64, 65, -1]], dtype=np.int8)  # row 0 = lowest y
    grid = OccupancyMap(occupancy, GridSpec(0.1, 1.5, -2.25, 3, 2))
    yaml_path, image_path = save_map(grid, tmp_path / "floor.yaml")

    data = image_path.read_bytes()
    assert data.startswith(b"P5\n")
    pixels = np.frombuffer(data[-6:], dtype=np.uint8).reshape(2, 3)
    np.testing.assert_array_equal(pixels, [[205, 0, 205], [254, 254, 205]])  # top row first
    assert yaml_path.read_text().splitlines() == [
        "image: floor.pgm",
        "mode: trinary",
        "resolution: 0.1",
        "origin: [1.5, -2.25, 0.0]",
        "negate: 0",
        "occupied_thresh: 0.65",
        "free_thresh: 0.196",
    ]


def test_save_rejects_other_formats_and_suffixes(tmp_path: Path) -> None:
    grid = OccupancyMap(np.zeros((2, 2), np.int8), GridSpec(0.05, 0, 0, 2, 2))
    with pytest.raises(ValueError, match="image_format"):
        save_map(grid, tmp_path / "m.yaml", image_format="png")
    with pytest.raises(ValueError, match=r"\.yaml"):
        save_map(grid, tmp_path / "m.txt")


# ----------------------------------------------------------------------- Nav2 semantics


def test_trinary_thresholds_are_strict_like_map_server(tmp_path: Path) -> None:
    # p = 1 - v / 255: 0 -> 1.0, 89 -> 0.651, 90 -> 0.647, 192 -> 0.247, 191 -> 0.251, 254 -> 0.004
    pixels = np.array([[0, 89, 90, 192, 191, 254]])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels), [[100, 100, -1, 0, -1, 0]])


def test_nav2_default_free_thresh_reads_unknown_grey_as_free(tmp_path: Path) -> None:
    # Nav2's map_saver default 0.25 turns its own 205 into free space; 0.196 keeps it unknown.
    pixels = np.array([[205]])
    assert load_pixels(tmp_path, pixels, free_thresh="0.25")[0, 0] == 0
    assert load_pixels(tmp_path, pixels, free_thresh="0.196")[0, 0] == -1


@pytest.mark.parametrize("negate", ["1", "true", "True"])
def test_negate_swaps_black_and_white(tmp_path: Path, negate: str) -> None:
    pixels = np.array([[0, 255, 128]])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, negate=negate), [[0, 100, -1]])
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, negate="0"), [[100, 0, -1]])


def test_scale_maps_between_thresholds_linearly(tmp_path: Path) -> None:
    # free 0.2, occupied 0.8: p(153) = 0.4 -> 33, p(102) = 0.6 -> 67, p(230) = 0.098 -> 0.
    pixels = np.array([[0, 25, 102, 153, 230, 255]])
    occupancy = load_pixels(
        tmp_path, pixels, mode="scale", free_thresh="0.2", occupied_thresh="0.8"
    )
    np.testing.assert_array_equal(occupancy, [[100, 100, 67, 33, 0, 0]])
    negated = load_pixels(
        tmp_path, pixels, mode="scale", free_thresh="0.2", occupied_thresh="0.8", negate="1"
    )
    np.testing.assert_array_equal(negated, [[0, 0, 33, 67, 100, 100]])


def test_raw_keeps_values_and_ignores_negate(tmp_path: Path) -> None:
    pixels = np.array([[0, 37, 100, 101, 205, 255]])
    expected = [[0, 37, 100, -1, -1, -1]]
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, mode="raw"), expected)
    np.testing.assert_array_equal(load_pixels(tmp_path, pixels, mode="raw", negate="1"), expected)


def test_rows_are_flipped_so_row_zero_is_the_lowest_y(tmp_path: Path) -> None:
    pixels = np.full((4, 5), 254)
    pixels[0, 0] = 0  # top-left pixel of the image
    write_pgm(tmp_path / "map.pgm", pixels)
    grid = load_map(write_yaml(tmp_path / "map.yaml", origin="[-1.0, 2.0, 0.5]"))
    assert grid.occupancy.shape == (4, 5)
    assert np.argwhere(grid.occupancy == 100).tolist() == [[3, 0]]
    x, y = grid.spec.cell_to_world(3, 0)
    assert (x, y) == pytest.approx((-1.0 + 0.025, 2.0 + 3.5 * 0.05))
    assert grid.origin_yaw == 0.5


def test_ascii_pgm_with_comments(tmp_path: Path) -> None:
    text = "P2\n# comment\n3 2\n# another\n255\n0 254 # inline\n205\n254 254 0\n"
    (tmp_path / "map.pgm").write_text(text)
    grid = load_map(write_yaml(tmp_path / "map.yaml", free_thresh="0.196"))
    np.testing.assert_array_equal(grid.occupancy[::-1], [[100, 0, -1], [0, 0, 100]])


def test_sixteen_bit_and_low_maxval_pgm_are_scaled(tmp_path: Path) -> None:
    write_pgm(tmp_path / "map.pgm", np.array([[0, 65535, 32768]]), maxval=65535)
    grid = load_map(write_yaml(tmp_path / "map.yaml"))
    np.testing.assert_array_equal(grid.occupancy, [[100, 0, -1]])
    write_pgm(tmp_path / "map.pgm", np.array([[0, 100, 50]]), maxval=100)
    grid = load_map(write_yaml(tmp_path / "map.yaml"))
    np.testing.assert_array_equal(grid.occupancy, [[100, 0, -1]])


@pytest.mark.parametrize("magic", ["P6", "P3"])
def test_colour_channels_are_averaged(tmp_path: Path, magic: str) -> None:
    # mean(255, 0, 0) = 85 -> p = 0.667 occupied; mean(0, 255, 255) = 170 -> p = 0.333 unknown.
    pixels = np.array([[[255, 0, 0], [0, 255, 255], [254, 254, 254]]])
    write_pgm(tmp_path / "map.pgm", pixels, magic=magic)
    grid = load_map(write_yaml(tmp_path / "map.yaml"))
    np.testing.assert_array_equal(grid.occupancy, [[100, -1, 0]])


def test_png_alpha_is_averaged_in_trinary_and_unknown_in_scale(tmp_path: Path) -> None:
    image_module = pytest.importorskip("PIL.Image")
    grey_alpha = np.array([[[254, 255], [254, 0], [0, 255], [0, 128]]], dtype=np.uint8)
    image_module.fromarray(grey_alpha, mode="LA").save(tmp_path / "map.png")
    write_yaml(tmp_path / "map.yaml", image="map.png")
    # Trinary: (3 * 254 + 0) / 4 = 190.5 -> p = 0.253 > 0.25: a transparent white pixel is unknown.
    np.testing.assert_array_equal(load_map(tmp_path / "map.yaml").occupancy, [[0, -1, 100, 100]])
    write_yaml(tmp_path / "map.yaml", image="map.png", mode="scale")
    np.testing.assert_array_equal(load_map(tmp_path / "map.yaml").occupancy, [[0, -1, 100, -1]])


def test_png_grey_and_rgb_match_pgm(tmp_path: Path) -> None:
    image_module = pytest.importorskip("PIL.Image")
    grey = np.array([[0, 100, 205, 254], [254, 254, 0, 0]], dtype=np.uint8)
    image_module.fromarray(grey, mode="L").save(tmp_path / "grey.png")
    image_module.fromarray(np.repeat(grey[:, :, None], 3, axis=2), mode="RGB").save(
        tmp_path / "rgb.png"
    )
    write_pgm(tmp_path / "grey.pgm", grey)
    results = []
    for name in ("grey.png", "rgb.png", "grey.pgm"):
        results.append(load_map(write_yaml(tmp_path / "map.yaml", image=name)).occupancy)
    np.testing.assert_array_equal(results[0], results[2])
    np.testing.assert_array_equal(results[1], results[2])


def test_png_without_pillow_names_the_missing_dependency(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "map.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 32)
    write_yaml(tmp_path / "map.yaml", image="map.png")
    monkeypatch.setitem(sys.modules, "PIL", None)  # makes ``from PIL import Image`` fail
    with pytest.raises(MapFormatError, match="pillow") as caught:
        load_map(tmp_path / "map.yaml")
    assert "map.png" in str(caught.value)


def test_image_path_is_relative_to_the_yaml_not_the_cwd(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    maps = tmp_path / "maps"
    maps.mkdir()
    write_pgm(maps / "map.pgm", np.array([[0, 254]]))
    write_yaml(maps / "map.yaml")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert load_map(Path("..") / "maps" / "map.yaml").occupancy.tolist() == [[100, 0]]
    write_yaml(elsewhere / "abs.yaml", image=str(maps / "map.pgm"))
    assert read_map_yaml(elsewhere / "abs.yaml").image_path == maps / "map.pgm"
    assert load_map("abs.yaml").occupancy.tolist() == [[100, 0]]


# ----------------------------------------------------------------------- real-format maps


def slam_toolbox_style_pgm(rng: np.random.Generator) -> np.ndarray:
    """A map_saver-style image: big unknown margin, a wall ring, free interior and noise."""
    pixels = np.full((300, 400), 205, dtype=np.uint8)
    interior = (slice(90, 210), slice(120, 300))
    pixels[85:215, 115:305] = 0  # wall ring, 5 px thick
    pixels[interior] = 254
    speckle = rng.random((120, 180)) < 0.02  # stray hits and unseen cells inside
    pixels[interior][speckle] = 0
    unseen = rng.random((120, 180)) < 0.01
    pixels[interior][unseen] = 205
    pixels[85:90, 200:215] = 254  # a door the laser looked through
    pixels[60:85, 195:220] = 254
    return pixels


def test_slam_toolbox_style_map_loads(tmp_path: Path) -> None:
    pixels = slam_toolbox_style_pgm(np.random.default_rng(3))
    write_pgm(tmp_path / "slam.pgm", pixels)
    write_yaml(
        tmp_path / "slam.yaml", image="slam.pgm", origin="[-10.0, -7.5, 0]", free_thresh="0.196"
    )
    grid = load_map(tmp_path / "slam.yaml")
    assert grid.spec == GridSpec(0.05, -10.0, -7.5, 400, 300)
    occupancy = grid.occupancy[::-1]
    np.testing.assert_array_equal(occupancy == -1, pixels == 205)
    np.testing.assert_array_equal(occupancy == 0, pixels == 254)
    np.testing.assert_array_equal(occupancy == 100, pixels == 0)
    assert grid.unknown_mask().mean() > 0.7  # most of such a map is the unknown margin


def test_small_slam_fixture_loads_with_expected_counts() -> None:
    grid = load_map(DATA / "small_slam.yaml")
    assert grid.spec == GridSpec(0.05, -3.2, -2.1, 120, 90)
    assert grid.origin_yaw == 0.0
    values, counts = np.unique(grid.occupancy, return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == {
        -1: 4807,
        0: 5275,
        100: 718,
    }
    # The fixture's top image row is unknown margin; its lowest map row likewise.
    assert (grid.occupancy[-1] == -1).all()
    assert (grid.occupancy[0] == -1).all()


def test_small_slam_fixture_agrees_with_pillow() -> None:
    image_module = pytest.importorskip("PIL.Image")
    with image_module.open(DATA / "small_slam.pgm") as image:
        pixels = np.asarray(image)
    occupancy = load_map(DATA / "small_slam.yaml").occupancy[::-1]
    np.testing.assert_array_equal(occupancy == 100, pixels == 0)
    np.testing.assert_array_equal(occupancy == 0, pixels == 254)
    np.testing.assert_array_equal(occupancy == -1, pixels == 205)


# ----------------------------------------------------------------------- errors


def test_missing_yaml_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(MapFormatError, match=r"nowhere\.yaml") as caught:
        load_map(tmp_path / "nowhere.yaml")
    assert "does not exist" in str(caught.value)


@pytest.mark.parametrize(
    ("overrides", "drop", "key", "fragment"),
    [
        ({}, ("image",), "image", "missing"),
        ({"image": '""'}, (), "image", "non-empty"),
        ({}, ("resolution",), "resolution", "missing"),
        ({"resolution": "fine"}, (), "resolution", "number"),
        ({"resolution": "true"}, (), "resolution", "number"),
        ({"resolution": "0"}, (), "resolution", "> 0"),
        ({"resolution": "-0.05"}, (), "resolution", "> 0"),
        ({}, ("origin",), "origin", "missing"),
        ({"origin": "[1.0, 2.0]"}, (), "origin", "3 finite numbers"),
        ({"origin": "5"}, (), "origin", "3 finite numbers"),
        ({"origin": "[1.0, east, 0]"}, (), "origin", "3 finite numbers"),
        ({}, ("negate",), "negate", "missing"),
        ({"negate": "2"}, (), "negate", "0, 1"),
        ({}, ("occupied_thresh",), "occupied_thresh", "missing"),
        ({}, ("free_thresh",), "free_thresh", "missing"),
        ({"occupied_thresh": "1.5"}, (), "occupied_thresh", "[0, 1]"),
        ({"free_thresh": "-0.1"}, (), "free_thresh", "[0, 1]"),
        ({"free_thresh": "0.7"}, (), "free_thresh", "smaller than 'occupied_thresh'"),
        ({"free_thresh": "0.65"}, (), "free_thresh", "smaller than 'occupied_thresh'"),
        ({"mode": "ternary"}, (), "mode", "trinary, scale, raw"),
    ],
)
def test_bad_yaml_values_name_file_and_key(
    tmp_path: Path, overrides: dict[str, str], drop: tuple[str, ...], key: str, fragment: str
) -> None:
    write_pgm(tmp_path / "map.pgm", np.array([[0]]))
    yaml_path = write_yaml(tmp_path / "bad.yaml", drop=drop, **overrides)
    with pytest.raises(MapFormatError) as caught:
        load_map(yaml_path)
    message = str(caught.value)
    assert str(yaml_path) in message
    assert f"'{key}'" in message
    assert fragment in message


def test_yaml_syntax_errors_name_file_and_line(tmp_path: Path) -> None:
    yaml_path = tmp_path / "nested.yaml"
    yaml_path.write_text("image: map.pgm\norigin:\n  - 1\n")
    with pytest.raises(MapFormatError, match="line 3") as caught:
        load_map(yaml_path)
    assert str(yaml_path) in str(caught.value)


def test_missing_image_names_the_resolved_path(tmp_path: Path) -> None:
    yaml_path = write_yaml(tmp_path / "map.yaml", image="sub/missing.pgm")
    with pytest.raises(MapFormatError) as caught:
        load_map(yaml_path)
    message = str(caught.value)
    assert str(tmp_path / "sub" / "missing.pgm") in message
    assert "'image'" in message and str(yaml_path) in message


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"P5\n4 4\n255\n" + bytes(10), "truncated P5 raster"),
        (b"P5\n4 4\n65535\n" + bytes(31), "truncated P5 raster"),
        (b"P5\n4", "garbled PNM header"),
        (b"P5\nfour 4\n255\n" + bytes(16), "expected width"),
        (b"P5\n0 4\n255\n", "size must be positive"),
        (b"P5\n4 4\n70000\n" + bytes(32), "maxval"),
        (b"P5\n2 1\n255", "whitespace after maxval"),
        (b"P2\n2 2\n255\n0 1 2\n", "truncated P2 raster"),
        (b"P2\n2 1\n255\n0 x1\n", "garbled ASCII raster"),
        (b"P2\n2 1\n100\n0 200\n", "sample values must be in 0..100"),
        (b"P4\n8 1\n\xff", "unsupported magic number"),
        (b"GIF89a....", "unsupported magic number"),
    ],
)
def test_bad_images_say_what_is_wrong(tmp_path: Path, content: bytes, fragment: str) -> None:
    (tmp_path / "map.pgm").write_bytes(content)
    with pytest.raises(MapFormatError) as caught:
        load_map(write_yaml(tmp_path / "map.yaml"))
    message = str(caught.value)
    assert fragment in message
    assert str(tmp_path / "map.pgm") in message


def test_garbled_png_is_a_map_format_error(tmp_path: Path) -> None:
    pytest.importorskip("PIL.Image")
    (tmp_path / "map.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 32)
    with pytest.raises(MapFormatError, match="PNG"):
        load_map(write_yaml(tmp_path / "map.yaml", image="map.png"))
