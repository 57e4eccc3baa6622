"""PX4 ULog files written byte by byte, read through pyulog into the contract."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.contracts.telemetry import TelemetrySource
from shared.protocols import detect_format, read_telemetry_bytes, read_telemetry_file
from shared.protocols.ulog import read_ulog
from tests.unit.protocols.proto_logs import T0, flight, ulog_log


def test_ulog_header_is_detected() -> None:
    data = ulog_log(flight(1.0))
    assert data[:7] == b"ULog\x01\x12\x35"
    assert detect_format(data[:4096]) == "ulog"


def test_global_position_attitude_and_gimbal_become_samples(tmp_path: Path) -> None:
    truth = flight(20.0)
    path = tmp_path / "log_3_2024-5-17-09-30-00.ulg"
    path.write_bytes(ulog_log(truth))
    samples, problems = read_telemetry_file(path, asset="px4")
    assert problems == []
    assert len(samples) == len(truth)
    for s, want in zip(samples, truth, strict=True):
        assert s.source is TelemetrySource.ULOG and s.asset == "px4"
        # boot clock to UTC by sensor_gps: the least delayed message gives the offset
        assert abs((s.sample_time - want.t).total_seconds()) < 0.0015
        assert (s.position.lat, s.position.lon) == pytest.approx((want.lat, want.lon), abs=1e-9)
        assert s.position.alt_m == pytest.approx(want.alt_msl, abs=1e-3) and s.position.alt_ref is AltitudeReference.MSL
        assert s.platform is not None
        assert s.platform.yaw_deg == pytest.approx(want.yaw, abs=1e-3)
        assert s.platform.pitch_deg == pytest.approx(want.pitch, abs=1e-3)
        assert s.platform.roll_deg == pytest.approx(want.roll, abs=1e-3)
        assert s.gimbal is not None and s.gimbal.frame is AngleFrame.EARTH
        assert s.gimbal.yaw_deg == pytest.approx(want.gimbal_yaw, abs=1e-3)
        assert s.gimbal.pitch_deg == pytest.approx(-40.0, abs=1e-3)
        assert s.velocity is not None and s.velocity.down == pytest.approx(-0.5, abs=1e-6)


@pytest.mark.parametrize("flags", [32, 0])
def test_gimbal_in_the_vehicle_frame_is_turned_by_the_heading(flags: int) -> None:
    truth = flight(3.0)
    samples, _ = read_telemetry_bytes(ulog_log(truth, gimbal_flags=flags), asset="px4")
    for s, want in zip(samples, truth, strict=True):
        assert s.gimbal is not None and s.gimbal.frame is AngleFrame.EARTH
        assert s.gimbal.yaw_deg == pytest.approx(want.gimbal_yaw, abs=0.02)


def test_without_gps_time_the_boot_clock_is_used_and_said(tmp_path: Path) -> None:
    path = tmp_path / "nogps.ulg"
    path.write_bytes(ulog_log(flight(2.0), with_gps=False))
    samples, problems = read_ulog(path, "px4")
    assert len(samples) == 10
    assert samples[0].sample_time.year == 1970 and samples[0].sample_time < T0
    assert [p.message for p in problems] == ["no GPS time in the log; sample times are boot times from 1970-01-01"]
    assert not problems[0].is_damage


@pytest.mark.parametrize("tail", [b"", b"\xff" * 33])
def test_cut_short_or_garbled_file_is_damage_and_keeps_what_was_read(tmp_path: Path, tail: bytes) -> None:
    data = ulog_log(flight(10.0))
    path = tmp_path / "cut.ulg"
    path.write_bytes(data[: len(data) * 2 // 3] + tail)
    samples, problems = read_ulog(path, "px4")
    assert 25 <= len(samples) < 50
    damage = [str(p) for p in problems if p.is_damage]
    assert len(damage) == 1, damage
    if not tail:
        assert damage[0].startswith("ulog: byte ") and damage[0].endswith("last message cut short")


def test_not_a_ulog(tmp_path: Path) -> None:
    path = tmp_path / "x.ulg"
    path.write_bytes(b"ULog nope")
    samples, problems = read_ulog(path, "px4")
    assert samples == [] and [p.message for p in problems] == ["not a ULog file (no ULog header)"]
    path.write_bytes(b"ULog\x01\x12\x35\x01")
    samples, problems = read_ulog(path, "px4")
    assert samples == [] and "unreadable ULog file" in problems[0].message and problems[0].is_damage
