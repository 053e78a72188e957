"""Point-to-line ICP (Censi 2008): align a laser scan to reference points with normals.

PLICP minimises the distance of each scan point to the *line* through its closest reference
point (the report's ``min_q sum_i (n_i^T [p_i (+) q - Pi{S_ref, p_i (+) q}])^2``), rather than
to the point itself as plain ICP does. Walls are lines, so the error the scan sees is the one
that matters, and convergence is quadratic near the solution where point-to-point ICP crawls.

Each iteration here: transform the scan by the current estimate, find the closest reference
point of every scan point (``scipy.spatial.cKDTree``), drop correspondences farther than a
gate and the worst ``1 - trim_fraction`` of the rest (outliers: moving things, new walls),
weight the rest with a Huber kernel and take one Gauss-Newton step on the linearised
point-to-line error. A weak prior toward the initial guess keeps directions the scan does not
constrain (a long featureless corridor) where odometry put them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from fleetd.core.geometry import Pose2D, wrap_angle


@dataclass(frozen=True, slots=True)
class IcpSettings:
    """How PLICP iterates and when its result is trusted.

    Attributes
    ----------
    max_iterations : int
        Gauss-Newton steps at most.
    max_correspondence_m : float
        Scan points farther than this from every reference point are not matched, m.
    trim_fraction : float
        Keep this fraction of the matched points, the closest ones (trimmed ICP).
    huber_m : float
        Residuals beyond this weigh less (Huber kernel), m.
    translation_tolerance_m, rotation_tolerance_rad : float
        Converged once a step moves less than both, or two steps in a row cancel to within
        them (the correspondences flip between two sets). A match that runs out of
        iterations still stands if its last step was within ten times these (the
        correspondences cycle among a few sets near the optimum).
    prior_weight : float
        Pull toward the initial guess, as a fraction of the scan's total weight (regularises
        directions the scan leaves unconstrained).
    min_inliers : int
        Fewer kept correspondences than this: the match is not trusted.
    min_inlier_fraction : float
        Fewer kept correspondences than this fraction of the scan's points: not trusted.
    max_rmse_m : float
        A larger point-to-line RMS error of the kept correspondences: not trusted, m.
    """

    max_iterations: int = 30
    max_correspondence_m: float = 0.3
    trim_fraction: float = 0.9
    huber_m: float = 0.03
    translation_tolerance_m: float = 1e-4
    rotation_tolerance_rad: float = 1e-4
    prior_weight: float = 1e-3
    min_inliers: int = 40
    min_inlier_fraction: float = 0.25
    max_rmse_m: float = 0.04


@dataclass(frozen=True, slots=True)
class ReferenceCloud:
    """Reference points with the unit normals of the lines through them, and their k-d tree.

    Attributes
    ----------
    points : (M, 2) float64
        Reference points, m.
    normals : (M, 2) float64
        Unit normal of the local line (principal direction of the point's neighbourhood).
    tree : scipy.spatial.cKDTree
        Nearest-neighbour index over ``points``.
    """

    points: np.ndarray
    normals: np.ndarray
    tree: cKDTree

    @classmethod
    def from_points(cls, points: np.ndarray, neighbours: int = 6) -> ReferenceCloud:
        """Index ``points`` and estimate each one's normal from its ``neighbours`` nearest.

        The normal is the eigenvector of the smallest eigenvalue of the neighbourhood's
        covariance (a line fit), computed for all points at once.
        """
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        tree = cKDTree(points)
        k = min(neighbours, len(points))
        if k < 2:
            normals = np.tile([1.0, 0.0], (len(points), 1))
            return cls(points, normals, tree)
        _, index = tree.query(points, k=k)
        local = points[index] - points[index].mean(axis=1, keepdims=True)
        sxx = np.einsum("nk,nk->n", local[..., 0], local[..., 0])
        syy = np.einsum("nk,nk->n", local[..., 1], local[..., 1])
        sxy = np.einsum("nk,nk->n", local[..., 0], local[..., 1])
        # direction of the line: half the angle of the covariance's principal axis
        line_angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
        normals = np.column_stack((-np.sin(line_angle), np.cos(line_angle)))
        return cls(points, normals, tree)


@dataclass(frozen=True, slots=True)
class IcpResult:
    """The outcome of one PLICP alignment.

    Attributes
    ----------
    pose : Pose2D
        Estimated pose of the scan's frame in the reference frame.
    iterations : int
        Gauss-Newton steps taken.
    converged : bool
        True when the last step was below the tolerances.
    inliers : int
        Correspondences kept in the last iteration.
    inlier_fraction : float
        ``inliers`` over the scan's points.
    rmse_m : float
        RMS point-to-line error of the kept correspondences, m.
    accepted : bool
        True when the result passed every quality check.
    reason : str
        Why it was not accepted ("" when it was).
    """

    pose: Pose2D
    iterations: int
    converged: bool
    inliers: int
    inlier_fraction: float
    rmse_m: float
    accepted: bool
    reason: str


def plicp(
    scan_points: np.ndarray,
    reference: ReferenceCloud,
    initial: Pose2D,
    settings: IcpSettings | None = None,
) -> IcpResult:
    """Align scan points (robot frame) to a reference cloud, starting from ``initial``.

    Parameters
    ----------
    scan_points : (N, 2) float
        Laser returns in the scan's own frame, m.
    reference : ReferenceCloud
        What to align to (a previous scan or map points), in the reference frame.
    initial : Pose2D
        Initial guess of the scan frame's pose in the reference frame (odometry).
    settings : IcpSettings, optional
        Iteration and acceptance parameters.

    Returns
    -------
    IcpResult
        The estimate with its quality figures; check ``accepted`` before trusting it.
    """
    settings = settings or IcpSettings()
    points = np.asarray(scan_points, dtype=np.float64).reshape(-1, 2)
    count = len(points)
    x = np.array([initial.x, initial.y, initial.theta], dtype=np.float64)
    prior = x.copy()
    iterations = 0
    converged = False
    inliers = 0
    rmse = math.inf
    previous = np.zeros(3)
    step = np.full(3, np.inf)
    for iterations in range(1, settings.max_iterations + 1):  # noqa: B007 - read after the loop
        found, inliers, rmse = _gauss_newton_step(points, reference, x, prior, settings)
        if found is None:
            break
        step = found
        x += step
        if _small(step, settings):
            converged = True
            break
        if _small(step + previous, settings):
            # correspondences flip between two sets: the optimum lies between them
            x -= 0.5 * step
            converged = True
            break
        previous = step
    pose = Pose2D(float(x[0]), float(x[1]), wrap_angle(float(x[2])))
    fraction = inliers / count if count else 0.0
    settled = converged or _small(0.1 * step, settings)
    reason = _rejection(settled, inliers, fraction, rmse, settings)
    return IcpResult(pose, iterations, converged, inliers, fraction, rmse, not reason, reason)


def _small(step: np.ndarray, settings: IcpSettings) -> bool:
    return bool(
        math.hypot(step[0], step[1]) < settings.translation_tolerance_m
        and abs(step[2]) < settings.rotation_tolerance_rad
    )


def _gauss_newton_step(
    points: np.ndarray,
    reference: ReferenceCloud,
    x: np.ndarray,
    prior: np.ndarray,
    settings: IcpSettings,
) -> tuple[np.ndarray | None, int, float]:
    """One Gauss-Newton step of the trimmed, Huber-weighted point-to-line problem."""
    cos_t, sin_t = math.cos(x[2]), math.sin(x[2])
    rotated = points @ np.array([[cos_t, sin_t], [-sin_t, cos_t]])
    moved = rotated + x[:2]
    distance, index = reference.tree.query(
        moved, k=1, distance_upper_bound=settings.max_correspondence_m
    )
    matched = np.flatnonzero(np.isfinite(distance))
    if len(matched) < 3:
        return None, len(matched), math.inf
    keep = max(3, int(settings.trim_fraction * len(matched)))
    if keep < len(matched):
        matched = matched[np.argpartition(distance[matched], keep - 1)[:keep]]
    normal = reference.normals[index[matched]]
    offset = moved[matched] - reference.points[index[matched]]
    residual = np.einsum("nk,nk->n", normal, offset)
    # d(moved)/d(theta) is the rotated point turned by +90 degrees
    lever = rotated[matched]
    jacobian = np.column_stack(
        (normal[:, 0], normal[:, 1], normal[:, 1] * lever[:, 0] - normal[:, 0] * lever[:, 1])
    )
    magnitude = np.abs(residual)
    weight = np.minimum(1.0, settings.huber_m / np.maximum(magnitude, 1e-12))
    hessian = jacobian.T @ (jacobian * weight[:, None])
    gradient = jacobian.T @ (weight * residual)
    # the prior: translation in m, rotation scaled by a typical lever arm of 1 m
    prior_strength = settings.prior_weight * float(weight.sum())
    hessian += prior_strength * np.eye(3)
    gradient += prior_strength * (x - prior)
    try:
        step = -np.linalg.solve(hessian, gradient)
    except np.linalg.LinAlgError:
        return None, len(matched), math.inf
    rmse = float(np.sqrt(np.mean(residual**2)))
    return step, len(matched), rmse


def _rejection(
    settled: bool, inliers: int, fraction: float, rmse: float, settings: IcpSettings
) -> str:
    """Why a match is not trusted, or "" when it is."""
    if inliers < settings.min_inliers:
        return f"{inliers} correspondences (< {settings.min_inliers})"
    if fraction < settings.min_inlier_fraction:
        return f"{fraction:.0%} of the scan matched (< {settings.min_inlier_fraction:.0%})"
    if not math.isfinite(rmse) or rmse > settings.max_rmse_m:
        return f"residual {rmse:.3f} m (> {settings.max_rmse_m} m)"
    if not settled:
        return f"not converged in {settings.max_iterations} iterations"
    return ""
