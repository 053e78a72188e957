"""nav2_map_server-compatible map files: a flat YAML plus a PGM/PPM/PNG image.

Loading follows ``nav2_map_server/src/map_io.cpp`` (``loadMapYaml`` / ``loadMapFromFile``):

- ``image`` is resolved against the YAML file's directory unless it is absolute.
- Every pixel's channels are averaged (a grey pixel counts as R = G = B). In ``trinary`` mode an
  image with an alpha channel averages the alpha (255 = opaque) in with the colours, as map_server
  does "to preserve existing behavior".
- ``shade = mean / maxval`` in [0, 1]; ``p = 1 - shade``, or ``p = shade`` when ``negate``.
- ``trinary``: ``p > occupied_thresh`` -> 100, ``p < free_thresh`` -> 0, otherwise -1.
- ``scale``: a pixel that is not fully opaque -> -1; otherwise as trinary, with the values in
  between mapped linearly, ``rint((p - free) / (occupied - free) * 100)``.
- ``raw``: ``round(shade * 255)`` kept when in 0..100, otherwise -1 (``negate`` is ignored).
- The image's top row is the map's highest y: rows are flipped into OccupancyGrid order.

Saving follows ``tryWriteMapToFile`` in trinary mode: an 8-bit P5 PGM with 0 for occupancy
>= 65, 254 for 0..25 and 205 for unknown or anything in between. The YAML carries
``occupied_thresh: 0.65`` and ``free_thresh: 0.196``. Nav2's map_saver writes ``free_thresh: 0.25``
by default, which reads its own unknown grey back as free (``p(205) = 50/255 = 0.196 < 0.25``,
slam_toolbox issue #587); 0.196 is ROS 1 map_saver's value and keeps 205 unknown, so a saved map
loads back with the same classification.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fleetd.core.grid import GridSpec
from fleetd.core.world.errors import WorldError
from fleetd.core.world.flat_yaml import FlatYamlError, format_scalar, parse_flat_yaml
from fleetd.core.world.occupancy_map import (
    DEFAULT_FREE_THRESH,
    DEFAULT_OCCUPIED_THRESH,
    OCCUPIED,
    UNKNOWN,
    OccupancyMap,
)

logger = logging.getLogger(__name__)

MAP_MODES = ("trinary", "scale", "raw")
"""The ``mode`` values nav2_map_server accepts."""

SAVED_OCCUPIED_THRESH = 0.65
"""``occupied_thresh`` written by :func:`save_map` (map_saver's default)."""
SAVED_FREE_THRESH = 0.196
"""``free_thresh`` written by :func:`save_map`: keeps the unknown grey 205 unknown on reload."""
PGM_OCCUPIED, PGM_UNKNOWN, PGM_FREE = 0, 205, 254
"""Grey levels map_saver writes in trinary mode."""

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNM_CHANNELS = {b"P2": 1, b"P3": 3, b"P5": 1, b"P6": 3}


class MapFormatError(WorldError):
    """A map YAML or image file is missing, malformed or inconsistent; the message names which."""


@dataclass(frozen=True, slots=True)
class MapMetadata:
    """The validated contents of a map YAML file.

    Attributes
    ----------
    yaml_path : Path
        The YAML file the metadata came from.
    image_path : Path
        The image file, resolved against the YAML file's directory.
    resolution : float
        m/cell.
    origin : tuple of float
        ``(x, y, yaw)`` of the lower-left cell's outer corner, metres and radians.
    negate : bool
        Whether dark pixels are free.
    occupied_thresh, free_thresh : float
        Occupancy probability thresholds in [0, 1], ``free_thresh < occupied_thresh``.
    mode : str
        One of :data:`MAP_MODES`.
    """

    yaml_path: Path
    image_path: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str


@dataclass(frozen=True, slots=True)
class _Raster:
    """Decoded image samples, top row first."""

    colour: np.ndarray  # (H, W, C) float64, C in {1, 3}
    alpha: np.ndarray | None  # (H, W) float64, maxval = opaque
    maxval: int


def _number(values: dict[str, Any], key: str, source: Path) -> float:
    """Return ``values[key]`` as a finite float, or fail naming the file and key."""
    if key not in values:
        raise MapFormatError(f"{source}: missing required key '{key}'")
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapFormatError(f"{source}: key '{key}' must be a finite number, got {value!r}")
    return float(value)


def read_map_yaml(yaml_path: str | Path) -> MapMetadata:
    """Read and validate a map YAML file without loading its image.

    Parameters
    ----------
    yaml_path : str or Path
        The map YAML file.

    Returns
    -------
    MapMetadata

    Raises
    ------
    MapFormatError
        The file is missing or unreadable, or a key is missing or invalid; the message names the
        file and the key.
    """
    path = Path(yaml_path)
    if not path.is_file():
        raise MapFormatError(f"map YAML file {path} does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapFormatError(f"map YAML file {path} cannot be read: {exc}") from exc
    try:
        values = parse_flat_yaml(text, str(path))
    except FlatYamlError as exc:
        raise MapFormatError(str(exc)) from exc

    image = values.get("image")
    if "image" not in values:
        raise MapFormatError(f"{path}: missing required key 'image'")
    if not isinstance(image, str) or not image.strip():
        raise MapFormatError(f"{path}: key 'image' must be a non-empty file name, got {image!r}")
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path

    resolution = _number(values, "resolution", path)
    if resolution <= 0.0:
        raise MapFormatError(f"{path}: key 'resolution' must be > 0 m/cell, got {resolution}")

    if "origin" not in values:
        raise MapFormatError(f"{path}: missing required key 'origin'")
    origin = values["origin"]
    if (
        not isinstance(origin, list)
        or len(origin) != 3
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in origin)
        or not all(math.isfinite(v) for v in origin)
    ):
        raise MapFormatError(
            f"{path}: key 'origin' must be a list of 3 finite numbers [x, y, yaw], got {origin!r}"
        )

    negate = values.get("negate")
    if "negate" not in values:
        raise MapFormatError(f"{path}: missing required key 'negate' (0 or 1)")
    if negate not in (0, 1) or isinstance(negate, float):
        raise MapFormatError(f"{path}: key 'negate' must be 0, 1, true or false, got {negate!r}")

    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        thresholds[key] = _number(values, key, path)
        if not 0.0 <= thresholds[key] <= 1.0:
            raise MapFormatError(f"{path}: key '{key}' must be in [0, 1], got {thresholds[key]}")
    if thresholds["free_thresh"] >= thresholds["occupied_thresh"]:
        raise MapFormatError(
            f"{path}: key 'free_thresh' ({thresholds['free_thresh']}) must be smaller than "
            f"'occupied_thresh' ({thresholds['occupied_thresh']})"
        )

    mode = values.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise MapFormatError(
            f"{path}: key 'mode' must be one of {', '.join(MAP_MODES)}, got {mode!r}"
        )
    extra = sorted(
        set(values) - {"image", "resolution", "origin", "negate", "mode"} - set(thresholds)
    )
    if extra:
        logger.debug("%s: ignoring keys %s", path, ", ".join(extra))
    return MapMetadata(
        yaml_path=path,
        image_path=image_path,
        resolution=resolution,
        origin=(float(origin[0]), float(origin[1]), float(origin[2])),
        negate=bool(negate),
        occupied_thresh=thresholds["occupied_thresh"],
        free_thresh=thresholds["free_thresh"],
        mode=mode,
    )


# --------------------------------------------------------------------------- images


def _pnm_header(data: bytes, source: Path) -> tuple[list[int], int]:
    """Read width, height and maxval after the magic; return them and the raster offset."""
    fields: list[int] = []
    index = 2
    while len(fields) < 3:
        while index < len(data) and data[index : index + 1].isspace():
            index += 1
        if index < len(data) and data[index : index + 1] == b"#":
            newline = data.find(b"\n", index)
            index = len(data) if newline < 0 else newline + 1
            continue
        start = index
        while index < len(data) and data[index : index + 1].isdigit():
            index += 1
        if start == index:
            what = ("width", "height", "maxval")[len(fields)]
            found = data[start : start + 10] if start < len(data) else b"end of file"
            raise MapFormatError(
                f"image {source}: garbled PNM header: expected {what}, found {found!r}"
            )
        fields.append(int(data[start:index]))
    if index >= len(data) or not data[index : index + 1].isspace():
        raise MapFormatError(
            f"image {source}: garbled PNM header: expected whitespace after maxval, "
            f"found {data[index : index + 10]!r}"
        )
    width, height, maxval = fields
    if width <= 0 or height <= 0:
        raise MapFormatError(f"image {source}: PNM size must be positive, got {width} x {height}")
    if not 1 <= maxval <= 65535:
        raise MapFormatError(f"image {source}: PNM maxval must be in 1..65535, got {maxval}")
    return fields, index + 1


def _read_pnm(data: bytes, source: Path) -> _Raster:
    """Decode a P2/P5 (grey) or P3/P6 (RGB) image, 8- or 16-bit."""
    magic = data[:2]
    channels = _PNM_CHANNELS[magic]
    (width, height, maxval), offset = _pnm_header(data, source)
    count = width * height * channels
    if magic in (b"P5", b"P6"):
        sample_bytes = 1 if maxval < 256 else 2
        needed = count * sample_bytes
        available = len(data) - offset
        if available < needed:
            raise MapFormatError(
                f"image {source}: truncated {magic.decode()} raster: {width} x {height} x "
                f"{channels} samples of {sample_bytes} byte(s) need {needed} bytes, "
                f"file has {available}"
            )
        dtype = np.uint8 if sample_bytes == 1 else np.dtype(">u2")
        samples = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    else:
        text = re.sub(rb"#[^\n]*", b" ", data[offset - 1 :])
        tokens = np.array(text.split())
        if tokens.size < count:
            raise MapFormatError(
                f"image {source}: truncated {magic.decode()} raster: {width} x {height} x "
                f"{channels} samples needed, file has {tokens.size}"
            )
        try:
            samples = tokens[:count].astype(np.int64)
        except ValueError as exc:
            raise MapFormatError(f"image {source}: garbled ASCII raster: {exc}") from None
    if samples.size and (samples.min() < 0 or samples.max() > maxval):
        raise MapFormatError(
            f"image {source}: garbled raster: sample values must be in 0..{maxval} (maxval), "
            f"found {int(samples.min())}..{int(samples.max())}"
        )
    colour = samples.astype(np.float64).reshape(height, width, channels)
    return _Raster(colour, None, maxval)


def _read_png(source: Path) -> _Raster:
    """Decode a PNG with Pillow (grey, grey+alpha, RGB, RGBA, palette, 16-bit grey)."""
    try:
        from PIL import Image
    except ImportError:
        raise MapFormatError(
            f"image {source}: reading PNG map images needs pillow, which is not installed "
            "(pip install pillow), or convert the image to PGM"
        ) from None
    try:
        with Image.open(source) as image:
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I"):
                samples = np.asarray(image, dtype=np.float64)
                return _Raster(samples[:, :, None], None, 65535)
            has_alpha = image.mode in ("LA", "PA", "RGBA") or "transparency" in image.info
            grey = image.mode in ("1", "L", "LA")
            target = ("LA" if has_alpha else "L") if grey else ("RGBA" if has_alpha else "RGB")
            converted = image if image.mode == target else image.convert(target)
            samples = np.asarray(converted, dtype=np.float64)
    except OSError as exc:
        raise MapFormatError(f"image {source}: cannot decode PNG: {exc}") from exc
    if samples.ndim == 2:
        samples = samples[:, :, None]
    if has_alpha:
        return _Raster(samples[:, :, :-1], samples[:, :, -1], 255)
    return _Raster(samples, None, 255)


def _read_image(source: Path, yaml_path: Path) -> _Raster:
    """Decode the map image, choosing the decoder from the file's magic bytes."""
    if not source.is_file():
        raise MapFormatError(f"{yaml_path}: key 'image': image file {source} does not exist")
    try:
        data = source.read_bytes()
    except OSError as exc:
        raise MapFormatError(f"{yaml_path}: key 'image': cannot read {source}: {exc}") from exc
    if data.startswith(_PNG_SIGNATURE):
        return _read_png(source)
    if data[:2] in _PNM_CHANNELS:
        return _read_pnm(data, source)
    raise MapFormatError(
        f"image {source}: unsupported magic number {data[:8]!r}; expected a PGM (P2, P5), "
        "PPM (P3, P6) or PNG image"
    )


def occupancy_from_raster(
    colour: np.ndarray, alpha: np.ndarray | None, maxval: int, metadata: MapMetadata
) -> np.ndarray:
    """Convert decoded pixels to occupancy values as nav2_map_server does.

    Parameters
    ----------
    colour : (H, W, C) float, C in {1, 3}
        Colour samples in ``0..maxval``, image row order (top row first).
    alpha : (H, W) float or None
        Alpha samples, ``maxval`` = opaque.
    maxval : int
        Sample value of full intensity.
    metadata : MapMetadata
        Supplies ``mode``, ``negate`` and the thresholds.

    Returns
    -------
    (H, W) int8
        Occupancy in image row order (not yet flipped).
    """
    colour_mean = colour.mean(axis=2)
    if metadata.mode == "trinary" and alpha is not None:
        colour_mean = (3.0 * colour_mean + alpha) / 4.0
    shade = colour_mean / float(maxval)
    if metadata.mode == "raw":
        value = np.floor(shade * 255.0 + 0.5)
        return np.where(value <= OCCUPIED, value, UNKNOWN).astype(np.int8)
    occ = shade if metadata.negate else 1.0 - shade
    occupied = metadata.occupied_thresh < occ
    free = occ < metadata.free_thresh
    if metadata.mode == "trinary":
        between = np.full(occ.shape, UNKNOWN, dtype=np.float64)
    else:
        span = metadata.occupied_thresh - metadata.free_thresh
        between = np.rint((occ - metadata.free_thresh) / span * 100.0)
    occupancy = np.where(occupied, OCCUPIED, np.where(free, 0, between))
    if metadata.mode == "scale" and alpha is not None:
        occupancy[alpha < maxval] = UNKNOWN
    return occupancy.astype(np.int8)


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Load a nav2_map_server map (YAML + image) into an OccupancyMap.

    Parameters
    ----------
    yaml_path : str or Path
        The map YAML file; its ``image`` is resolved against the YAML's directory.

    Returns
    -------
    OccupancyMap
        Occupancy in OccupancyGrid order (row 0 = lowest y), ``spec.origin_x/y`` and
        ``origin_yaw`` from ``origin``.

    Raises
    ------
    MapFormatError
        See :func:`read_map_yaml`; also a missing, truncated, garbled or unsupported image.
    """
    metadata = read_map_yaml(yaml_path)
    raster = _read_image(metadata.image_path, metadata.yaml_path)
    occupancy = occupancy_from_raster(raster.colour, raster.alpha, raster.maxval, metadata)
    occupancy = np.ascontiguousarray(occupancy[::-1])
    height, width = occupancy.shape
    spec = GridSpec(metadata.resolution, metadata.origin[0], metadata.origin[1], width, height)
    logger.debug(
        "loaded map %s: %d x %d cells @ %g m/cell, mode %s",
        metadata.image_path,
        width,
        height,
        metadata.resolution,
        metadata.mode,
    )
    return OccupancyMap(occupancy, spec, metadata.origin[2])


def save_map(
    grid: OccupancyMap, yaml_path: str | Path, *, image_format: str = "pgm"
) -> tuple[Path, Path]:
    """Write a map as map_saver does in trinary mode.

    Parameters
    ----------
    grid : OccupancyMap
        The map to save.
    yaml_path : str or Path
        Destination YAML file, ending in ``.yaml`` or ``.yml``. The image is written next to it
        with the same stem and a ``.pgm`` suffix; the YAML names it relative to itself.
    image_format : {"pgm"}
        Only 8-bit binary PGM (P5) is written.

    Returns
    -------
    (Path, Path)
        The YAML path and the image path.
    """
    if image_format != "pgm":
        raise ValueError(f"image_format must be 'pgm', got {image_format!r}")
    yaml_file = Path(yaml_path)
    if yaml_file.suffix not in (".yaml", ".yml"):
        raise ValueError(f"yaml_path must end with .yaml or .yml, got {yaml_file}")
    image_file = yaml_file.with_suffix(".pgm")

    occupancy = grid.occupancy
    pixels = np.full(occupancy.shape, PGM_UNKNOWN, dtype=np.uint8)
    pixels[(occupancy >= 0) & (occupancy <= DEFAULT_FREE_THRESH)] = PGM_FREE
    pixels[occupancy >= DEFAULT_OCCUPIED_THRESH] = PGM_OCCUPIED
    spec = grid.spec
    header = (
        f"P5\n# CREATOR: fleetd save_map {spec.resolution:.3f} m/pix\n"
        f"{spec.width} {spec.height}\n255\n"
    ).encode("ascii")
    image_file.write_bytes(header + np.ascontiguousarray(pixels[::-1]).tobytes())

    lines = [
        f"image: {format_scalar(image_file.name)}",
        "mode: trinary",
        f"resolution: {float(spec.resolution)!r}",
        f"origin: [{float(spec.origin_x)!r}, {float(spec.origin_y)!r}, {float(grid.origin_yaw)!r}]",
        "negate: 0",
        f"occupied_thresh: {SAVED_OCCUPIED_THRESH!r}",
        f"free_thresh: {SAVED_FREE_THRESH!r}",
    ]
    yaml_file.write_text("\n".join(lines) + "\n", encoding="utf-8")
    logger.debug("saved map %s (%d x %d cells)", yaml_file, spec.width, spec.height)
    return yaml_file, image_file
