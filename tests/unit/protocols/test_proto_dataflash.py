"""ArduPilot DataFlash .BIN logs written byte by byte, read through pymavlink's DFReader into the contract."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.contracts.telemetry import TelemetrySource
from shared.protocols import detect_format, read_telemetry_bytes, read_telemetry_file
from shared.protocols.dataflash import read_dataflash
from shared.protocols.dataflash_write import DataFlashWriter
from tests.unit.protocols.proto_logs import boot_us, dataflash_log, flight, gps_week_ms


def test_log_starts_with_fmt_and_is_detected() -> None:
    data = dataflash_log(flight(2.0))
    assert data[:4] == bytes.fromhex("A3958080")
    assert detect_format(data[:4096]) == "dataflash"


def test_gps_attitude_and_mount_become_samples(tmp_path: Path) -> None:
    truth = flight(20.0)
    path = tmp_path / "00000042.BIN"
    path.write_bytes(dataflash_log(truth))
    samples, problems = read_telemetry_file(path)
    assert problems == []
    assert len(samples) == len(truth)
    for s, want in zip(samples, truth, strict=True):
        assert s.source is TelemetrySource.DATAFLASH and s.asset == "00000042"
        # the fix time from GPS week and milliseconds (leap seconds removed), not the time it was logged
        assert abs((s.sample_time - want.t).total_seconds()) < 0.0015
        assert (s.position.lat, s.position.lon) == pytest.approx((want.lat, want.lon), abs=2e-7)
        assert s.position.alt_m == pytest.approx(want.alt_msl, abs=0.01) and s.position.alt_ref is AltitudeReference.MSL
        assert s.platform is not None
        assert (s.platform.yaw_deg, s.platform.pitch_deg, s.platform.roll_deg) == pytest.approx(
            (want.yaw, want.pitch, want.roll), abs=0.011
        )
        assert s.gimbal is not None and s.gimbal.frame is AngleFrame.EARTH
        assert s.gimbal.yaw_deg == pytest.approx(want.gimbal_yaw, abs=1e-3)
        assert s.gimbal.pitch_deg == pytest.approx(-40.0, abs=1e-4)
        assert s.velocity is not None
        assert s.velocity.down == pytest.approx(-0.5, abs=1e-6)
        assert (s.velocity.north**2 + s.velocity.east**2) ** 0.5 == pytest.approx(8.0, abs=1e-5)
    assert [s.sample_time for s in samples] == sorted(s.sample_time for s in samples)


def test_mount_yaw_relative_to_the_heading_is_moved_to_the_earth_frame(tmp_path: Path) -> None:
    truth = flight(4.0)
    path = tmp_path / "rel.bin"
    path.write_bytes(dataflash_log(truth, yaw_in_earth_frame=False))
    samples, _ = read_dataflash(path, "uav1")
    for s, want in zip(samples, truth, strict=True):
        assert s.gimbal is not None and s.gimbal.frame is AngleFrame.EARTH
        assert s.gimbal.yaw_deg == pytest.approx(want.gimbal_yaw, abs=0.02)


def test_gps_without_fix_gives_no_sample_and_a_note(tmp_path: Path) -> None:
    path = tmp_path / "nofix.bin"
    path.write_bytes(dataflash_log(flight(2.0), fix=1))
    samples, problems = read_dataflash(path, "uav1")
    assert samples == []
    assert [p.message for p in problems] == ["10 GPS messages without a 3D fix; no sample"]
    assert not problems[0].is_damage


def test_damage_is_named_and_the_rest_is_read() -> None:
    data = bytearray(dataflash_log(flight(10.0)))
    cut = len(data) // 2
    data[cut : cut + 60] = bytes(60)  # zeroed bytes in the middle
    samples, problems = read_telemetry_bytes(bytes(data[:-5]), asset="uav1")  # and cut inside the last message
    assert 45 <= len(samples) <= 50
    messages = [str(p) for p in problems]
    assert sum(p.is_damage for p in problems) == 2, messages
    assert any("bytes that are no message" in m for m in messages), messages
    assert messages[-1].startswith("dataflash: byte ") and messages[-1].endswith("last message cut short")


def test_fixes_before_the_first_attitude_are_samples_with_attitude_unknown(tmp_path: Path) -> None:
    truth = flight(4.0)
    out = io.BytesIO()
    w = DataFlashWriter(out)
    for k, s in enumerate(truth):
        t = boot_us(s.t)
        if k >= 5:  # the attitude estimator starts a second after the GPS
            w.write("ATT", t, 0.0, s.roll, 0.0, s.pitch, 0.0, s.yaw, 0.0, 0.0, 0)
        week, ms = gps_week_ms(s.t)
        w.write("GPS", t, 0, 3, ms, week, 14, 0.7, s.lat, s.lon, s.alt_msl, 1.0, 0.0, 0.0, 0.0, 1)
    path = tmp_path / "early.bin"
    path.write_bytes(out.getvalue())
    samples, problems = read_dataflash(path, "uav1")
    assert len(samples) == len(truth)
    # attitude from 1.0 s on: the fixes more than 0.5 s before it have none (the 4th is paired with it)
    assert [s.platform is None for s in samples] == [True] * 3 + [False] * (len(truth) - 3)
    assert [str(p) for p in problems] == ["dataflash: 3 positions without an attitude within 0.5 s; attitude unknown"]
    assert not problems[0].is_damage


def test_not_a_dataflash_log(tmp_path: Path) -> None:
    path = tmp_path / "x.bin"
    path.write_bytes(b"\x00" * 100)
    samples, problems = read_dataflash(path, "uav1")
    assert samples == [] and [p.message for p in problems] == [
        "not a DataFlash log (it does not start with an FMT message)"
    ]
    path.write_bytes(bytes.fromhex("A39580") + b"\x01" * 5)
    samples, problems = read_dataflash(path, "uav1")
    assert samples == [] and problems
