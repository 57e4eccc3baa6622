"""Pose at capture time: linear positions, slerped attitudes (across the yaw wrap), quality flags."""

from __future__ import annotations

import threading
import time
from datetime import timedelta

import numpy as np
import pytest

from services.ingest.alignment import AlignedPose, PoseBuffer, slerp
from shared.contracts.common import AngleFrame, Attitude, GeoPosition, GimbalAttitude, Pose, VelocityNED
from shared.contracts.frames import PoseQuality
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.geometry.rotation import euler_zyx_to_matrix, interpolate_rotations
from shared.protocols.rotations import quat_from_ypr, ypr_from_quat
from tests.unit.ingest.ingest_media import T0, flight, yaw_error


def sample(
    t_s: float,
    *,
    yaw: float = 0.0,
    lat: float = 38.0,
    lon: float = 23.0,
    gimbal_yaw: float | None = None,
    velocity: VelocityNED | None = None,
) -> Telemetry:
    gimbal = None
    if gimbal_yaw is not None:
        gimbal = GimbalAttitude(yaw_deg=gimbal_yaw, pitch_deg=-30.0, roll_deg=0.0, frame=AngleFrame.EARTH)
    return Telemetry(
        asset="a",
        sample_time=T0 + timedelta(seconds=t_s),
        source=TelemetrySource.JSON,
        position=GeoPosition(lat=lat, lon=lon, alt_m=100.0),
        platform=Attitude(yaw_deg=yaw, pitch_deg=0.0, roll_deg=0.0),
        gimbal=gimbal,
        velocity=velocity,
    )


def at(buffer: PoseBuffer, t_s: float) -> AlignedPose:
    return buffer.at(T0 + timedelta(seconds=t_s))


def test_positions_linear_and_age_to_nearest_sample() -> None:
    buffer = PoseBuffer()
    buffer.extend([sample(0.0, lat=38.0), sample(1.0, lat=38.001)])
    aligned = at(buffer, 0.25)
    assert aligned.quality is PoseQuality.INTERPOLATED
    assert aligned.pose is not None
    assert aligned.pose.position.lat == pytest.approx(38.00025, abs=1e-9)
    assert aligned.age_s == pytest.approx(0.25)


def test_yaw_slerp_takes_the_short_way_across_north() -> None:
    buffer = PoseBuffer()
    buffer.extend([sample(0.0, yaw=350.0, gimbal_yaw=-170.0), sample(1.0, yaw=10.0, gimbal_yaw=170.0)])
    pose = at(buffer, 0.5).pose
    assert pose is not None and pose.platform is not None and pose.gimbal is not None
    assert yaw_error(pose.platform.yaw_deg, 0.0) < 1e-6  # a linear blend would say 180
    assert yaw_error(pose.gimbal.yaw_deg, 180.0) < 1e-6  # -170 -> 170 passes through 180, not 0
    assert pose.gimbal.pitch_deg == pytest.approx(-30.0)
    quarter = at(buffer, 0.25).pose
    assert quarter is not None and quarter.platform is not None
    assert yaw_error(quarter.platform.yaw_deg, 355.0) < 1e-6


def test_flight_through_south_matches_truth_between_samples() -> None:
    truth = flight("a", 4.0, rate_hz=50.0, yaw0=175.0, yaw_rate=5.0)
    buffer = PoseBuffer()
    buffer.extend(truth[::10])  # 5 Hz telemetry
    for k in range(3, 190, 7):
        aligned = buffer.at(truth[k].sample_time)
        assert aligned.quality is PoseQuality.INTERPOLATED
        assert aligned.pose is not None and aligned.pose.platform is not None
        assert yaw_error(aligned.pose.platform.yaw_deg, truth[k].platform.yaw_deg) < 0.05  # type: ignore[union-attr]
        assert aligned.pose.position.lat == pytest.approx(truth[k].position.lat, abs=1e-8)


def test_longitude_across_the_antimeridian() -> None:
    buffer = PoseBuffer()
    buffer.extend([sample(0.0, lon=179.9), sample(1.0, lon=-179.9)])
    pose = at(buffer, 0.5).pose
    assert pose is not None and abs(abs(pose.position.lon) - 180.0) < 1e-9


def test_short_extrapolation_follows_velocity_then_stale_then_missing() -> None:
    buffer = PoseBuffer(max_extrapolation_s=0.5, max_age_s=5.0)
    buffer.extend([sample(0.0), sample(1.0, velocity=VelocityNED(north=11.1, east=0.0, down=0.0))])
    ahead = at(buffer, 1.4)
    assert ahead.quality is PoseQuality.EXTRAPOLATED and ahead.age_s == pytest.approx(0.4)
    assert ahead.pose is not None
    assert (ahead.pose.position.lat - 38.0) * 111_000 == pytest.approx(11.1 * 0.4, rel=0.01)
    stale = at(buffer, 3.0)
    assert stale.quality is PoseQuality.STALE and stale.pose is not None and stale.age_s == pytest.approx(2.0)
    missing = at(buffer, 7.0)
    assert missing.quality is PoseQuality.MISSING and missing.pose is None and missing.age_s == pytest.approx(6.0)


def test_gap_in_telemetry_is_stale_not_interpolated() -> None:
    buffer = PoseBuffer(max_gap_s=2.0)
    buffer.extend([sample(0.0, yaw=0.0), sample(5.0, yaw=90.0)])
    aligned = at(buffer, 1.0)
    assert aligned.quality is PoseQuality.STALE
    assert aligned.pose is not None and aligned.pose.platform is not None and aligned.pose.platform.yaw_deg == 0.0


def test_empty_fixed_and_out_of_order() -> None:
    assert at(PoseBuffer(), 0.0).quality is PoseQuality.MISSING
    fixed = Pose(position=GeoPosition(lat=1.0, lon=2.0, alt_m=3.0))
    aligned = at(PoseBuffer(fixed=fixed), 123.0)
    assert aligned.quality is PoseQuality.FIXED and aligned.pose == fixed and aligned.age_s is None
    buffer = PoseBuffer(max_samples=3)
    for t in (2.0, 0.0, 1.0, 3.0):
        buffer.add(sample(t, lat=38.0 + t / 1000))
    assert len(buffer) == 3  # the oldest was dropped
    newest = buffer.newest
    assert newest is not None and newest.sample_time == T0 + timedelta(seconds=3)
    mid = at(buffer, 1.5).pose
    assert mid is not None and mid.position.lat == pytest.approx(38.0015)


def test_quaternion_slerp_agrees_with_shared_geometry() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        a = (rng.uniform(-180, 180), rng.uniform(-85, 85), rng.uniform(-180, 180))
        b = (rng.uniform(-180, 180), rng.uniform(-85, 85), rng.uniform(-180, 180))
        f = float(rng.uniform(0, 1))
        ours = euler_zyx_to_matrix(*ypr_from_quat(slerp(quat_from_ypr(*a), quat_from_ypr(*b), f)))
        theirs = interpolate_rotations([0.0, 1.0], np.stack([euler_zyx_to_matrix(*a), euler_zyx_to_matrix(*b)]), [f])[0]
        assert np.allclose(ours, theirs, atol=1e-9)


def test_wait_past_returns_when_a_later_sample_arrives() -> None:
    buffer = PoseBuffer()
    buffer.add(sample(0.0))
    assert not buffer.wait_past(T0 + timedelta(seconds=0.5), 0.05)
    timer = threading.Timer(0.05, lambda: buffer.add(sample(1.0)))
    timer.start()
    started = time.monotonic()
    assert buffer.wait_past(T0 + timedelta(seconds=0.5), 2.0)
    assert time.monotonic() - started < 1.0
    assert at(buffer, 0.5).quality is PoseQuality.INTERPOLATED
    assert PoseBuffer(fixed=Pose(position=GeoPosition(lat=0, lon=0, alt_m=0))).wait_past(T0, 0.0)
