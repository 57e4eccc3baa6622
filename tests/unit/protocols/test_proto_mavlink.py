"""MAVLink 2 on bytes: encoders checked by pymavlink's own parser, commands, and the sample decoder."""

from __future__ import annotations

import math
from datetime import timedelta

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.protocols.mavlink_commands import MavlinkCommandEncoder
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import tlog_record
from shared.protocols.rotations import gimbal_in_earth
from tests.unit.protocols.proto_builders import T0, T0_US, sample


def _parse(frames: list[bytes]) -> list[mavlink2.MAVLink_message]:
    parser = mavlink2.MAVLink(None)
    messages = parser.parse_buffer(b"".join(frames)) or []
    assert len(messages) == len(frames)
    return messages


def test_telemetry_frames_are_mavlink2_and_decode_with_pymavlink() -> None:
    s = sample(2)
    frames = MavlinkEncoder(system_id=7).telemetry_frames(s, 1234, home_alt_msl_m=300.0)
    assert all(f[0] == 0xFD for f in frames)
    att, gimbal, fov, gpi = _parse(frames)
    assert [m.get_type() for m in (att, gimbal, fov, gpi)] == [
        "ATTITUDE",
        "GIMBAL_DEVICE_ATTITUDE_STATUS",
        "CAMERA_FOV_STATUS",
        "GLOBAL_POSITION_INT",
    ]
    assert {m.get_srcSystem() for m in (att, gpi, gimbal, fov)} == {7}
    assert (att.get_srcComponent(), gimbal.get_srcComponent(), fov.get_srcComponent()) == (1, 154, 100)
    assert gpi.lat == round(s.position.lat * 1e7) and gpi.lon == round(s.position.lon * 1e7)
    assert gpi.alt == round(s.position.alt_m * 1000)
    assert gpi.relative_alt == round((s.position.alt_m - 300.0) * 1000)
    assert gpi.time_boot_ms == 1234 and gpi.hdg == round(s.platform.yaw_deg * 100)
    assert math.degrees(att.yaw) == pytest.approx(s.platform.yaw_deg, abs=1e-4)
    assert math.degrees(att.pitch) == pytest.approx(2.5, abs=1e-4)
    assert gimbal.flags & mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
    assert math.degrees(gimbal.delta_yaw) == pytest.approx(s.platform.yaw_deg, abs=1e-4)
    assert fov.hfov == pytest.approx(62.0) and fov.vfov == pytest.approx(37.0)


def test_sequence_numbers_count_per_component() -> None:
    encoder = MavlinkEncoder()
    frames = [encoder.attitude(i, yaw_deg=0, pitch_deg=0, roll_deg=0) for i in range(3)]
    frames.append(encoder.camera_fov_status(0, hfov_deg=50, vfov_deg=30))
    assert [m.get_seq() for m in _parse(frames)] == [0, 1, 2, 0]


def test_vehicle_frame_gimbal_sets_its_flag() -> None:
    frame = MavlinkEncoder().gimbal_device_attitude_status(
        5, yaw_deg=20.0, pitch_deg=-45.0, roll_deg=0.0, earth_frame=False
    )
    (msg,) = _parse([frame])
    assert msg.flags & mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
    assert not msg.flags & mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
    assert math.isnan(msg.delta_yaw)


def test_roi_command_int_carries_the_altitude_frame() -> None:
    commander = MavlinkCommandEncoder()
    (msl,) = _parse(
        [commander.set_roi_location_int(1, 1, lat_deg=45.1, lon_deg=7.6, alt_m=250.0, alt_ref=AltitudeReference.MSL)]
    )
    assert msl.get_type() == "COMMAND_INT" and msl.command == mavlink2.MAV_CMD_DO_SET_ROI_LOCATION
    assert (msl.x, msl.y, msl.z) == (451_000_000, 76_000_000, 250.0)
    assert msl.frame == mavlink2.MAV_FRAME_GLOBAL
    assert (msl.get_srcSystem(), msl.get_srcComponent()) == (255, mavlink2.MAV_COMP_ID_MISSIONPLANNER)
    (home,) = _parse(
        [commander.set_roi_location_int(1, 1, lat_deg=45.1, lon_deg=7.6, alt_m=50.0, alt_ref=AltitudeReference.HOME)]
    )
    assert home.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT
    with pytest.raises(ValueError, match="ellipsoid"):
        commander.set_roi_location_int(1, 1, lat_deg=0, lon_deg=0, alt_m=0, alt_ref=AltitudeReference.ELLIPSOID)


def test_roi_command_long_and_gimbal_pitchyaw() -> None:
    commander = MavlinkCommandEncoder()
    long_cmd, pitchyaw = _parse(
        [
            commander.set_roi_location_long(1, 1, lat_deg=45.1, lon_deg=7.6, alt_m=250.0),
            commander.gimbal_manager_set_pitchyaw(1, 1, pitch_deg=-30.0, yaw_deg=90.0, yaw_in_earth_frame=True),
        ]
    )
    assert long_cmd.get_type() == "COMMAND_LONG" and long_cmd.command == mavlink2.MAV_CMD_DO_SET_ROI_LOCATION
    assert (long_cmd.param5, long_cmd.param6, long_cmd.param7) == pytest.approx((45.1, 7.6, 250.0))
    assert pitchyaw.get_type() == "GIMBAL_MANAGER_SET_PITCHYAW"
    assert math.degrees(pitchyaw.pitch) == pytest.approx(-30.0) and math.degrees(pitchyaw.yaw) == pytest.approx(90.0)
    assert pitchyaw.flags & mavlink2.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME
    assert math.isnan(pitchyaw.pitch_rate)


def _tlog(records: list[tuple[bytes, int]]) -> bytes:
    return b"".join(tlog_record(frame, stamp) for frame, stamp in records)


def test_samples_combine_latest_messages_in_explicit_frames() -> None:
    encoder = MavlinkEncoder()
    s = sample(0)
    data = _tlog([(f, T0_US + 5_000) for f in encoder.telemetry_frames(s, 0)])
    decoder = MavlinkTelemetryDecoder("uav1")
    (out,) = decoder.feed_tlog(data)
    assert decoder.problems == []
    assert decoder.messages == 4
    assert out.position.alt_ref is AltitudeReference.MSL
    assert out.position.lat == pytest.approx(s.position.lat, abs=1e-7)
    assert out.platform.yaw_deg == pytest.approx(s.platform.yaw_deg, abs=1e-4)
    assert out.gimbal is not None and out.gimbal.frame is AngleFrame.EARTH
    assert s.gimbal is not None
    expected = gimbal_in_earth(s.platform, s.gimbal)
    assert out.gimbal.yaw_deg == pytest.approx(expected.yaw_deg, abs=1e-4)
    assert out.gimbal.pitch_deg == pytest.approx(expected.pitch_deg, abs=1e-4)
    assert out.camera is not None and out.camera.hfov_deg == pytest.approx(62.0)
    assert out.velocity is not None and out.velocity.north == 0.0


def test_vehicle_frame_gimbal_yaw_is_moved_to_earth_with_the_heading() -> None:
    encoder = MavlinkEncoder()
    frames = [
        encoder.attitude(10, yaw_deg=100.0, pitch_deg=0.0, roll_deg=0.0),
        encoder.gimbal_device_attitude_status(10, yaw_deg=-30.0, pitch_deg=-60.0, roll_deg=0.0, earth_frame=False),
        encoder.global_position_int(10, lat_deg=45.0, lon_deg=7.0, alt_msl_m=200.0, relative_alt_m=50.0),
    ]
    (out,) = MavlinkTelemetryDecoder("uav1").feed_tlog(_tlog([(f, T0_US) for f in frames]))
    assert out.gimbal is not None and out.gimbal.frame is AngleFrame.EARTH
    angles = (out.gimbal.yaw_deg, out.gimbal.pitch_deg, out.gimbal.roll_deg)
    assert angles == pytest.approx((70.0, -60.0, 0.0), abs=1e-4)


def test_position_without_recent_attitude_is_a_sample_with_attitude_unknown() -> None:
    encoder = MavlinkEncoder()
    gpi = encoder.global_position_int(0, lat_deg=45.0, lon_deg=7.0, alt_msl_m=200.0, relative_alt_m=50.0)
    att = encoder.attitude(0, yaw_deg=10.0, pitch_deg=0.0, roll_deg=0.0)
    decoder = MavlinkTelemetryDecoder("uav1", max_age_ms=500)
    late = _tlog([(gpi, T0_US), (att, T0_US + 1000), (gpi, T0_US + 2000), (gpi, T0_US + 900_000)])
    samples = decoder.feed_tlog(late)
    assert [s.platform is not None for s in samples] == [False, True, False]
    assert samples[1].platform is not None and samples[1].platform.yaw_deg == pytest.approx(10.0)
    assert all(s.position.lat == pytest.approx(45.0) for s in samples)
    assert [p.message for p in decoder.problems] == [
        "GLOBAL_POSITION_INT without a recent ATTITUDE; attitude unknown"
    ] * 2
    assert not any(p.is_damage for p in decoder.problems)


def test_sample_time_takes_the_smallest_delay_or_system_time() -> None:
    encoder = MavlinkEncoder()

    def pair(boot_ms: int) -> list[bytes]:
        return [
            encoder.attitude(boot_ms, yaw_deg=0, pitch_deg=0, roll_deg=0),
            encoder.global_position_int(boot_ms, lat_deg=45.0, lon_deg=7.0, alt_msl_m=200.0, relative_alt_m=0.0),
        ]

    jitter = [30_000, 2_000, 9_000]
    records = [(f, T0_US + 100_000 * i + jitter[i]) for i in range(3) for f in pair(100 * i)]
    samples = MavlinkTelemetryDecoder("uav1").feed_tlog(_tlog(records))
    assert [s.sample_time - T0 for s in samples] == [timedelta(microseconds=us) for us in (30_000, 102_000, 202_000)]
    stamped = _tlog([(encoder.system_time(0, time_unix_us=T0_US - 500_000), T0_US), *records])
    samples = MavlinkTelemetryDecoder("uav1").feed_tlog(stamped)
    assert [s.sample_time - T0 for s in samples] == [timedelta(milliseconds=ms) for ms in (-500, -400, -300)]


def test_datagrams_use_their_arrival_time_and_other_systems_are_ignored() -> None:
    ours, theirs = MavlinkEncoder(system_id=1), MavlinkEncoder(system_id=2)
    decoder = MavlinkTelemetryDecoder("uav1", system_id=1)
    datagram = b"".join(ours.telemetry_frames(sample(0), 1000))
    other = b"".join(theirs.telemetry_frames(sample(1), 1000))
    samples = decoder.feed_datagram(other, T0) + decoder.feed_datagram(datagram, T0 + timedelta(seconds=2))
    assert len(samples) == 1
    assert samples[0].sample_time == T0 + timedelta(seconds=2)
    assert [p.message for p in decoder.problems] == ["ignoring system 2; reading system 1"]


def test_bad_crc_and_garbage_are_problems_not_crashes() -> None:
    frames = MavlinkEncoder().telemetry_frames(sample(0), 0)
    corrupted = bytearray(frames[-1])
    corrupted[15] ^= 0x55
    decoder = MavlinkTelemetryDecoder("uav1")
    out = decoder.feed_datagram(b"\x01\x02\x03" + b"".join(frames[:-1]) + bytes(corrupted), T0)
    out += decoder.feed_datagram(frames[-1][:9], T0)
    decoder.finish()
    assert out == []
    messages = [p.message for p in decoder.problems]
    assert messages[0] == "skipped 3 bytes that are not MAVLink"
    assert messages[1].startswith("truncated frame at the end")
    assert messages[2].startswith("undecodable frame: invalid MAVLink CRC")


def test_reboot_resets_the_clock() -> None:
    encoder = MavlinkEncoder()

    def pair(boot_ms: int) -> list[bytes]:
        return [
            encoder.attitude(boot_ms, yaw_deg=0, pitch_deg=0, roll_deg=0),
            encoder.global_position_int(boot_ms, lat_deg=45.0, lon_deg=7.0, alt_msl_m=200.0, relative_alt_m=0.0),
        ]

    records = [(f, T0_US) for f in pair(600_000)] + [(f, T0_US + 10_000_000) for f in pair(0)]
    samples = MavlinkTelemetryDecoder("uav1").feed_tlog(_tlog(records))
    assert [s.sample_time - T0 for s in samples] == [timedelta(0), timedelta(seconds=10)]
