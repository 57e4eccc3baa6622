"""Onboard logs for the tests, written byte by byte: an ArduPilot DataFlash .BIN and a PX4 ULog of one flight."""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from shared.protocols.dataflash_write import DataFlashWriter
from shared.protocols.rotations import quat_from_ypr
from shared.protocols.ulog_write import UlogWriter

T0 = datetime(2024, 5, 17, 9, 30, 0, tzinfo=UTC)
GPS_EPOCH = datetime(1980, 1, 6, tzinfo=UTC)
LEAP_S = 18
BOOT_AT_T0_US = 95_000_000
"""The autopilot booted 95 s before T0."""


@dataclass(frozen=True)
class Truth:
    """The flight at one instant: what the logs are written from."""

    t: datetime
    lat: float
    lon: float
    alt_msl: float
    yaw: float
    pitch: float
    roll: float
    gimbal_yaw: float
    gimbal_pitch: float
    speed: float
    course: float
    climb: float


def flight(seconds: float, rate_hz: float = 5.0) -> list[Truth]:
    """A UAV flying east then turning, climbing slowly, its gimbal looking 40 degrees down to the right."""
    out = []
    for k in range(round(seconds * rate_hz)):
        s = k / rate_hz
        yaw = (80.0 + 3.0 * s) % 360.0
        out.append(
            Truth(
                t=T0 + timedelta(seconds=s),
                lat=45.07 + 2e-5 * s,
                lon=7.68 + 1e-4 * s,
                alt_msl=320.0 + 0.5 * s,
                yaw=yaw,
                pitch=-4.0 + 0.1 * s,
                roll=2.0,
                gimbal_yaw=(yaw + 30.0) % 360.0,
                gimbal_pitch=-40.0,
                speed=8.0,
                course=78.0,
                climb=0.5,
            )
        )
    return out


def boot_us(t: datetime) -> int:
    """The autopilot's boot clock at UTC ``t``."""
    return BOOT_AT_T0_US + round((t - T0).total_seconds() * 1e6)


def gps_week_ms(t: datetime) -> tuple[int, int]:
    """GPS week and milliseconds of the week of UTC ``t``."""
    gps = t + timedelta(seconds=LEAP_S) - GPS_EPOCH
    week, rest = divmod(gps, timedelta(weeks=1))
    return week, round(rest.total_seconds() * 1000)


def dataflash_log(truth: list[Truth], *, yaw_in_earth_frame: bool = True, fix: int = 3) -> bytes:
    """A DataFlash log: ATT a little before each GPS, MNT after it, a second GPS instance, noise messages."""
    out = io.BytesIO()
    w = DataFlashWriter(out)
    w.write("MSG", 1000, "ArduCopter V4.5.1 (test)")
    w.write("PARM", 1200, "GPS_TYPE", 1.0)
    for s in truth:
        t = boot_us(s.t)
        w.write("ATT", t - 20_000, 0.0, s.roll, 0.0, s.pitch, 0.0, s.yaw, 0.0, 0.0, 0)
        w.write("IMU", t - 10_000, 0, 400, 0.01, 0.02, 0.03, 0.1, 0.2, -9.8, 0, 0, 25.0, 1, 1, 400, 400)
        week, ms = gps_week_ms(s.t)
        # logged 40 ms after the fix it reports: the reader must take the fix time from GMS/GWk
        w.write(
            "GPS", t + 40_000, 0, fix, ms, week, 14, 0.7, s.lat, s.lon, s.alt_msl, s.speed, s.course, -s.climb, 0.0, 1
        )
        w.write("GPS", t + 41_000, 1, 3, ms, week, 9, 1.2, s.lat + 0.01, s.lon, s.alt_msl, 0.0, 0.0, 0.0, 0.0, 1)
        yaw_e = s.gimbal_yaw if yaw_in_earth_frame else math.nan
        relative = ((s.gimbal_yaw - s.yaw + 180.0) % 360.0) - 180.0
        w.write("MNT", t + 60_000, 0, 0.0, 0.0, s.gimbal_pitch, s.gimbal_pitch, relative, relative, yaw_e, yaw_e)
        w.write("BARO", t + 70_000, 0, s.alt_msl - 300.0, s.alt_msl, 101000.0, 25.0, 0.5, 1000, 0.0, 25.0, 1)
    return out.getvalue()


def _q(yaw: float, pitch: float, roll: float) -> list[float]:
    return list(quat_from_ypr(yaw, pitch, roll))


def ulog_log(truth: list[Truth], *, gimbal_flags: int = 64, with_gps: bool = True) -> bytes:
    """A ULog: attitude at 5x the position rate, local position velocity, sensor_gps with UTC, gimbal status."""
    out = io.BytesIO()
    w = UlogWriter(out, start_us=BOOT_AT_T0_US - 10_000_000)
    w.info("sys_name", "PX4")
    for k, s in enumerate(truth):
        t = boot_us(s.t)
        for j in range(5):
            w.write("vehicle_attitude", [t - 15_000 + 40_000 * j, t, *_q(s.yaw, s.pitch, s.roll), 0, 0, 0, 0, 0])
        w.write(
            "vehicle_global_position", [t, t, s.lat, s.lon, s.alt_msl, s.alt_msl + 47.0, 0, 1, 2, 0, 0, 0, False, False]
        )
        vn = s.speed * math.cos(math.radians(s.course))
        ve = s.speed * math.sin(math.radians(s.course))
        w.write("vehicle_local_position", [t + 2_000, 0, 0, 0, vn, ve, -s.climb, 45.07, 7.68, 300.0, 0.0])
        if with_gps:
            utc = round((s.t - datetime(1970, 1, 1, tzinfo=UTC)).total_seconds() * 1e6)
            delay = 1_000 if k % 5 == 0 else 60_000  # received 60 ms after the fix, now and then 1 ms
            w.write(
                "sensor_gps",
                [
                    t + delay,
                    utc,
                    round(s.lat * 1e7),
                    round(s.lon * 1e7),
                    round(s.alt_msl * 1e3),
                    0,
                    s.speed,
                    vn,
                    ve,
                    0,
                    3,
                    14,
                ],
            )
        if gimbal_flags & 64:
            gimbal = _q(s.gimbal_yaw, s.gimbal_pitch, 0.0)
        else:
            gimbal = _q(s.gimbal_yaw - s.yaw, s.gimbal_pitch, 0.0)
        w.write("gimbal_device_attitude_status", [t + 5_000, 1, 154, gimbal_flags, *gimbal, 0, 0, 0, 0, 0.0, 0.0, 0])
        w.write("battery_status", [t + 7_000, 16.1, 9.5, 0.7])
    return out.getvalue()
