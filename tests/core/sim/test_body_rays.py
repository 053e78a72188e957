"""The closed-form beam-body intersection agrees with Bullet's own ray test of the URDF body."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pybullet
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.sim.body_rays import BodyCylinder, scan_plane_sections, segment_body_fractions
from fleetd.core.sim.lidar import LidarSpec, ray_segments

URDF = resources.files("fleetd.core.sim").joinpath("diffbot.urdf")


@pytest.fixture(scope="module")
def body() -> BodyCylinder:
    with resources.as_file(URDF) as path:
        return BodyCylinder.from_urdf(path)


def test_the_body_cylinder_is_read_from_the_urdf(body):
    assert body == BodyCylinder(radius_m=0.1, centre_height_m=0.072, half_length_m=0.06)


def test_a_link_without_a_cylinder_is_refused_by_name(tmp_path):
    urdf = tmp_path / "box.urdf"
    urdf.write_text(
        '<robot name="r"><link name="base_link"><collision><geometry>'
        '<box size="0.2 0.2 0.1"/></geometry></collision></link></robot>'
    )
    with pytest.raises(ValueError, match="'base_link' has no cylinder"):
        BodyCylinder.from_urdf(urdf)
    with pytest.raises(ValueError, match="no link named 'chassis'"):
        BodyCylinder.from_urdf(urdf, link="chassis")


def bullet_fractions(bodies: list[tuple[Pose2D, float]], starts, ends) -> np.ndarray:
    """Fractions where Bullet's ray test meets real URDF bodies (``inf``: no hit)."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        with resources.as_file(URDF) as path:
            for pose, tilt in bodies:
                pybullet.loadURDF(
                    str(path),
                    [pose.x, pose.y, 0.033],
                    pybullet.getQuaternionFromEuler([tilt, 0.5 * tilt, pose.theta]),
                    useFixedBase=True,
                    physicsClientId=client,
                )
        results = pybullet.rayTestBatch(starts, ends, physicsClientId=client)
    finally:
        pybullet.disconnect(physicsClientId=client)
    return np.array([result[2] if result[0] >= 0 else np.inf for result in results])


def test_beams_meet_the_bodies_where_bullet_says(body):
    lidar = LidarSpec()
    sensor = Pose2D(0.0, 0.0, 0.3)
    others = [(Pose2D(0.6, 0.1, 1.0), 0.0), (Pose2D(-0.35, 0.25, 0.0), 0.02),
              (Pose2D(0.1, -1.9, 2.0), -0.03), (Pose2D(3.0, 3.0, 0.0), 0.0)]  # fmt: skip
    starts, ends = ray_segments(lidar, [sensor])
    expected = bullet_fractions(others, starts, ends)

    positions = np.array([(pose.x, pose.y, 0.033) for pose, _ in others])
    quaternions = np.array(
        [pybullet.getQuaternionFromEuler([tilt, 0.5 * tilt, pose.theta]) for pose, tilt in others]
    )
    centres, crossed = scan_plane_sections(positions, quaternions, body, lidar.mount_height_m)
    assert crossed.all()
    owners = np.full(len(starts), -1)
    fractions = segment_body_fractions(starts, ends, owners, centres, body.radius_m)

    # Bullet's GJK cast is approximate (1-2 mm early head-on, worse at grazing incidence):
    # compare where no beam passes within 0.09-0.105 m of a body's axis
    direction = (ends - starts)[:, :2]
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    offset = centres[None, :, :] - starts[:, None, :2]
    ahead = np.einsum("rbk,rk->rb", offset, direction) > 0.0
    miss_distance = np.abs(
        direction[:, None, 0] * offset[:, :, 1] - direction[:, None, 1] * offset[:, :, 0]
    )
    grazing = np.any(ahead & (miss_distance > 0.09) & (miss_distance < 0.105), axis=1)
    assert np.isfinite(expected[~grazing]).sum() > 40  # three bodies in range, many beams
    np.testing.assert_array_equal(np.isfinite(fractions[~grazing]), np.isfinite(expected[~grazing]))
    hits = np.isfinite(expected) & ~grazing
    span = lidar.range_max_m - lidar.ray_start_m
    assert np.abs(fractions[hits] - expected[hits]).max() * span < 0.003  # m
    # and the closed form is exact: a head-on beam ends on the surface
    head_on = np.argmin(np.where(np.isfinite(fractions), miss_distance[:, 0], np.inf))
    hit_point = starts[head_on, :2] + fractions[head_on] * (ends - starts)[head_on, :2]
    assert np.linalg.norm(hit_point - centres[0]) == pytest.approx(body.radius_m, abs=1e-12)


def test_a_beam_skips_its_own_body_and_starts_inside_another(body):
    centres = np.array([[0.0, 0.0], [0.15, 0.0], [1.0, 0.0]])
    starts = np.array([[0.11, 0.0], [0.11, 0.0], [-0.11, 0.0]])
    ends = np.array([[3.5, 0.0], [3.5, 0.0], [-3.5, 0.0]])
    owners = np.array([0, 1, 0])
    fractions = segment_body_fractions(starts, ends, owners, centres, body.radius_m)
    assert fractions[0] == 0.0  # starts inside body 1
    assert fractions[1] == pytest.approx((0.9 - 0.11) / 3.39)  # skips body 1, meets body 2
    assert np.isinf(fractions[2])  # nothing behind


def test_a_body_out_of_the_scan_plane_is_not_crossed(body):
    positions = np.array([[0.0, 0.0, 0.033], [1.0, 0.0, 0.5]])
    quaternions = np.array([[0.0, 0.0, 0.0, 1.0]] * 2)
    centres, crossed = scan_plane_sections(positions, quaternions, body, 0.12)
    assert crossed.tolist() == [True, False]
    # a beam towards the lifted body passes under it
    starts, ends = np.array([[0.11, 0.0]]), np.array([[3.5, 0.0]])
    fractions = segment_body_fractions(starts, ends, np.array([0]), centres, body.radius_m, crossed)
    assert np.isinf(fractions[0])
    assert segment_body_fractions(starts, ends, np.array([0]), centres, body.radius_m)[0] < 1.0
