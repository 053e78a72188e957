"""Where LiDAR beams enter the robots' cylindrical bodies, computed exactly.

Bullet ray-tests a convex body with a GJK cast, a few microseconds per ray whose segment
crosses the body's bounding box. Every beam of a robot starts inside its own box (just outside
its body), and robots close together cross each other's boxes with most of their beams: amid
eight clustered robots that was three quarters of a sweep. A body's section by the scan plane
is a circle (an ellipse stretched by less than 1e-5 m at tilts under 0.8 degrees), and a
segment meets a circle in closed form, so the simulation hides the robots from Bullet's ray
test and intersects their circles here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from pathlib import Path


@dataclass(frozen=True, slots=True)
class BodyCylinder:
    """A robot body's collision cylinder, upright in the base frame.

    Attributes
    ----------
    radius_m : float
        Cylinder radius, m.
    centre_height_m : float
        Height of the cylinder's centre above the base frame's origin, m.
    half_length_m : float
        Half the cylinder's length along its axis (the base frame's z), m.
    """

    radius_m: float
    centre_height_m: float
    half_length_m: float

    @classmethod
    def from_urdf(cls, path: Path, link: str = "base_link") -> BodyCylinder:
        """Read the cylinder collision geometry of one link of a URDF.

        Raises
        ------
        ValueError
            When the link is missing, has no cylinder collision or its cylinder is not upright.
        """
        robot = ElementTree.parse(path).getroot()
        element = robot.find(f"link[@name='{link}']")
        if element is None:
            raise ValueError(f"{path}: no link named {link!r}")
        cylinder = element.find("collision/geometry/cylinder")
        if cylinder is None:
            raise ValueError(f"{path}: link {link!r} has no cylinder collision geometry")
        origin = element.find("collision/origin")
        xyz = [0.0, 0.0, 0.0]
        rpy = [0.0, 0.0, 0.0]
        if origin is not None:
            xyz = [float(value) for value in origin.get("xyz", "0 0 0").split()]
            rpy = [float(value) for value in origin.get("rpy", "0 0 0").split()]
        if any(rpy[:2]) or any(xyz[:2]):
            raise ValueError(
                f"{path}: link {link!r}: the body cylinder must be upright on the base origin "
                f"(collision origin xyz={xyz}, rpy={rpy})"
            )
        return cls(
            radius_m=float(cylinder.get("radius", "nan")),
            centre_height_m=xyz[2],
            half_length_m=0.5 * float(cylinder.get("length", "nan")),
        )


def scan_plane_sections(
    positions: np.ndarray, quaternions: np.ndarray, body: BodyCylinder, height_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return where each body's axis crosses the scan plane, and whether its body is there.

    Parameters
    ----------
    positions : (N, 3) float64, m
        Base frame origins in the world.
    quaternions : (N, 4) float64
        Base frame orientations, (x, y, z, w) as Bullet gives them.
    body : BodyCylinder
        The bodies' collision cylinder.
    height_m : float
        Height of the scan plane above the floor, m.

    Returns
    -------
    centres : (N, 2) float64, m
        World (x, y) of the axis at the scan plane: the centre of the body's section.
    crossed : (N,) bool
        Whether the plane cuts the cylinder between its end caps.
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    x, y, z, w = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4).T
    # the base frame's z axis in the world: the rotation matrix's third column
    axis = np.column_stack(
        (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))
    )
    centre = positions + body.centre_height_m * axis
    upright = axis[:, 2] > 1e-6
    along = np.where(upright, (height_m - centre[:, 2]) / np.where(upright, axis[:, 2], 1.0), 0.0)
    section = centre[:, :2] + along[:, None] * axis[:, :2]
    return section, upright & (np.abs(along) <= body.half_length_m)


@numba.njit(cache=True, nogil=True)
def _fractions_kernel(
    starts, ends, owners, centres, present, radius
):  # pragma: no cover - compiled
    fractions = np.full(starts.shape[0], np.inf)
    squared_radius = radius * radius
    for ray in range(starts.shape[0]):
        dx = ends[ray, 0] - starts[ray, 0]
        dy = ends[ray, 1] - starts[ray, 1]
        squared_length = dx * dx + dy * dy
        if squared_length == 0.0:
            continue
        best = np.inf
        for body in range(centres.shape[0]):
            if body == owners[ray] or not present[body]:
                continue
            rel_x = starts[ray, 0] - centres[body, 0]
            rel_y = starts[ray, 1] - centres[body, 1]
            inside = rel_x * rel_x + rel_y * rel_y - squared_radius
            if inside <= 0.0:
                best = 0.0  # the segment starts in the body
                break
            along = rel_x * dx + rel_y * dy
            if along >= 0.0:
                continue  # the body is behind the start
            discriminant = along * along - squared_length * inside
            if discriminant < 0.0:
                continue
            entry = (-along - math.sqrt(discriminant)) / squared_length
            if entry <= 1.0 and entry < best:
                best = entry
        fractions[ray] = best
    return fractions


def segment_body_fractions(
    starts: np.ndarray,
    ends: np.ndarray,
    owners: np.ndarray,
    centres: np.ndarray,
    radius_m: float,
    present: np.ndarray | None = None,
) -> np.ndarray:
    """Return the fraction along each segment where it first enters a round body.

    The segments are a batched ray test's (planar: only x and y are read); each one skips the
    body of the robot that casts it.

    Parameters
    ----------
    starts, ends : (N, 2) or (N, 3) float64, m
        Segment end points in the world.
    owners : (N,) int
        Index in ``centres`` of the body each segment is cast from (-1: none).
    centres : (M, 2) float64, m
        Centres of the bodies' sections by the scan plane.
    radius_m : float
        The bodies' radius, m.
    present : (M,) bool, optional
        The bodies the scan plane cuts (default: all); the others are skipped.

    Returns
    -------
    (N,) float64
        Fraction of each segment, in [0, 1], where it enters the nearest body; ``inf`` where it
        meets none. A segment starting inside a body enters it at 0.
    """
    centres = np.ascontiguousarray(centres, dtype=np.float64).reshape(-1, 2)
    if present is None:
        present = np.ones(len(centres), dtype=np.bool_)
    return _fractions_kernel(
        np.ascontiguousarray(np.asarray(starts, dtype=np.float64)[:, :2]),
        np.ascontiguousarray(np.asarray(ends, dtype=np.float64)[:, :2]),
        np.ascontiguousarray(owners, dtype=np.int64),
        centres,
        np.ascontiguousarray(present, dtype=np.bool_),
        float(radius_m),
    )
