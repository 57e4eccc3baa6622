"""World-to-pixel projection through ECEF: known geometry, earth curvature, lever arm."""

from __future__ import annotations

import numpy as np

from shared.geometry.camera import Distortion, Intrinsics
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ned, ned_to_geodetic
from shared.geometry.projection import CameraPose, world_to_camera, world_to_pixel
from shared.geometry.rotation import Attitude, camera_to_ned

INTR = Intrinsics.from_hfov(1920, 1080, 60.0, Distortion(k1=-0.1, k2=0.01))


def test_nadir_camera_sees_point_below_at_principal_point() -> None:
    pose = CameraPose(47.0, 8.0, 600.0, camera_to_ned(Attitude(0, 0, 0), Attitude(0, -90, 0), "earth"))
    uv, valid = world_to_pixel(pose, INTR, 47.0, 8.0, 500.0)
    assert valid[0]
    assert np.allclose(uv[0], [INTR.cx, INTR.cy], atol=1e-6)
    north = ned_to_geodetic([[10.0, 0.0, 100.0]], LocalOrigin(47.0, 8.0, 600.0))
    uv, _ = world_to_pixel(pose, INTR, *north)
    assert uv[0, 1] < INTR.cy and abs(uv[0, 0] - INTR.cx) < 1e-6  # north is at the top of the image


def test_earth_curvature_is_included() -> None:
    pose = CameraPose(0.0, 30.0, 100.0, camera_to_ned(Attitude(0, 0, 0), Attitude(90, 0, 0), "earth"))
    lat, lon, _ = ned_to_geodetic([[0.0, 5000.0, 0.0]], LocalOrigin(0.0, 30.0, 100.0))
    h_same = np.array([100.0])  # same ellipsoidal height, 5 km east: below the tangent plane
    cam = world_to_camera(pose, lat, lon, h_same)
    drop = 5000.0**2 / (2 * 6378137.0)
    assert abs(cam[0, 1] - drop) < 0.01  # camera y is down
    pinhole = Intrinsics.from_hfov(1920, 1080, 60.0)
    uv, valid = world_to_pixel(pose, pinhole, lat, lon, h_same)
    assert valid[0] and abs(uv[0, 1] - (pinhole.cy + pinhole.fy * drop / 5000.0)) < 2e-3


def test_points_behind_are_invalid() -> None:
    pose = CameraPose(47.0, 8.0, 600.0, camera_to_ned(Attitude(0, 0, 0), Attitude(0, -30, 0), "earth"))
    lat, lon, h = ned_to_geodetic([[-200.0, 0.0, 100.0], [200.0, 0.0, 100.0]], LocalOrigin(47.0, 8.0, 600.0))
    uv, valid = world_to_pixel(pose, INTR, lat, lon, h)
    assert list(valid) == [False, True] and np.all(np.isnan(uv[0]))


def test_lever_arm_moves_projection_centre() -> None:
    plat = Attitude(90.0, 0.0, 0.0)
    pose = CameraPose.from_platform(47.0, 8.0, 600.0, plat, Attitude(0, -90, 0), "earth", [2.0, 0.0, 0.5])
    ned = geodetic_to_ned(pose.lat, pose.lon, pose.h_ellipsoid, LocalOrigin(47.0, 8.0, 600.0))
    assert np.allclose(ned, [[0.0, 2.0, 0.5]], atol=1e-6)
    assert np.allclose(pose.R_cam_to_ned[:, 2], [0, 0, 1], atol=1e-6)
