"""Gimbal angles towards a WGS84 point or through a pixel, from the current pose."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import pytest

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import Ground
from services.ingest.pointing import PointingError, aim_at, aim_through_pixel, ellipsoid_height, in_ellipsoid_heights
from shared.contracts.common import AltitudeReference, AngleFrame, Attitude, GeoPosition, GimbalAttitude, Pose
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.geometry.camera import Intrinsics

GROUND = Ground(height_m=200.0, geoid_undulation_m=35.0)


def pose(alt_msl: float = 265.0, gimbal: GimbalAttitude | None = None) -> Pose:
    return Pose(
        position=GeoPosition(lat=38.0, lon=23.0, alt_m=alt_msl, alt_ref=AltitudeReference.MSL),
        platform=Attitude(yaw_deg=90.0, pitch_deg=0.0, roll_deg=0.0),
        gimbal=gimbal,
    )


def test_heights_to_ellipsoid() -> None:
    assert ellipsoid_height(GeoPosition(lat=0, lon=0, alt_m=10.0, alt_ref=AltitudeReference.MSL), GROUND) == 45.0
    assert ellipsoid_height(GeoPosition(lat=0, lon=0, alt_m=10.0, alt_ref=AltitudeReference.HOME), GROUND) == 210.0
    assert ellipsoid_height(GeoPosition(lat=0, lon=0, alt_m=10.0, alt_ref=AltitudeReference.HOME), GROUND, 5.0) == 15


def test_aim_at_ground_points_north_and_east() -> None:
    # camera 100 m above the ground (265 MSL + 35 = 300 ellipsoid; ground 200)
    north = aim_at(pose(), GROUND, 38.0 + 100.0 / 111_000.0, 23.0, None)
    assert north.yaw_deg == pytest.approx(0.0, abs=0.05) or north.yaw_deg == pytest.approx(360.0, abs=0.05)
    assert north.pitch_deg == pytest.approx(-45.0, abs=0.1)
    east = aim_at(pose(), GROUND, 38.0, 23.0 + 100.0 / (111_320.0 * math.cos(math.radians(38.0))), 300.0)
    assert east.yaw_deg == pytest.approx(90.0, abs=0.1) and east.pitch_deg == pytest.approx(0.0, abs=0.1)
    with pytest.raises(PointingError):
        aim_at(pose(), GROUND, 38.0, 23.0, 300.0)


def test_pixel_centre_is_the_optical_axis_and_right_is_clockwise() -> None:
    intr = Intrinsics.from_hfov(641, 481, 60.0)
    g = GimbalAttitude(yaw_deg=30.0, pitch_deg=-20.0, roll_deg=0.0, frame=AngleFrame.EARTH)
    centre = aim_through_pixel(pose(gimbal=g), intr, intr.cx, intr.cy)
    assert centre.yaw_deg == pytest.approx(30.0, abs=1e-6) and centre.pitch_deg == pytest.approx(-20.0, abs=1e-6)
    right = aim_through_pixel(pose(gimbal=g), intr, intr.cx + 100, intr.cy)
    assert right.yaw_deg > 30.0
    body = aim_through_pixel(pose(), intr, intr.cx, intr.cy)  # no gimbal: along the nose (platform yaw 90)
    assert body.yaw_deg == pytest.approx(90.0, abs=1e-6)
    with pytest.raises(PointingError, match="outside"):
        aim_through_pixel(pose(gimbal=g), intr, 5000, 10)


def _msl_sample(home_alt_m: float | None = None) -> Telemetry:
    return Telemetry(
        asset="mast1",
        sample_time=datetime(2026, 12, 20, tzinfo=UTC),
        source=TelemetrySource.KLV,
        position=GeoPosition(lat=38.1, lon=23.78, alt_m=244.8, alt_ref=AltitudeReference.MSL),
        platform=Attitude(yaw_deg=55.0, pitch_deg=0.0, roll_deg=0.0),
        frame_center=GeoPosition(lat=38.101, lon=23.781, alt_m=232.8, alt_ref=AltitudeReference.MSL),
        home_alt_m=home_alt_m,
    )


def test_a_sea_level_sample_is_published_in_ellipsoidal_heights_with_the_assets_ground_as_home() -> None:
    ground = Ground(height_m=267.8, geoid_undulation_m=35.0)
    out = in_ellipsoid_heights(_msl_sample(), ground)
    assert out.position.alt_ref is AltitudeReference.ELLIPSOID and out.position.alt_m == pytest.approx(279.8)
    assert out.frame_center is not None and out.frame_center.alt_m == pytest.approx(267.8)
    assert out.home_alt_m == 267.8  # 12 m above its ground, as the workstation draws the footprint from
    assert in_ellipsoid_heights(out, ground) == out  # idempotent: a second pass changes nothing
    assert in_ellipsoid_heights(_msl_sample(home_alt_m=270.0), ground).home_alt_m == 270.0  # a reported home stays


def test_a_pose_buffer_prepares_each_sample_it_takes() -> None:
    ground = Ground(height_m=267.8, geoid_undulation_m=35.0)
    poses = PoseBuffer(prepare=lambda s: in_ellipsoid_heights(s, ground))
    sample = _msl_sample()
    poses.add(sample)
    aligned = poses.at(sample.sample_time)
    assert aligned.pose is not None and aligned.pose.position.alt_ref is AltitudeReference.ELLIPSOID
    assert aligned.pose.position.alt_m == pytest.approx(279.8)
