"""Telemetry readers: samples per second on a generated one-hour flight log of each format (goal: each hour in < 5 s).

Each file is written with the project's own writers, at the rates real aircraft log at, with the other
messages a real log carries around the ones read:

- ``srt``: a DJI enterprise SRT, one cue per video frame at 30 fps (108,000 cues an hour);
- ``tlog``: MAVLink at 10 Hz (ATTITUDE, GIMBAL_DEVICE_ATTITUDE_STATUS, CAMERA_FOV_STATUS, GLOBAL_POSITION_INT)
  with HEARTBEAT, SYS_STATUS 1 Hz, VFR_HUD 4 Hz and SYSTEM_TIME 1 Hz beside them;
- ``klv``: MISB ST 0601 at 30 Hz with frame centre and corners;
- ``dataflash``: ArduPilot GPS 10 Hz, ATT 25 Hz, MNT 10 Hz, IMU 50 Hz, BARO 10 Hz;
- ``ulog``: PX4 global position 10 Hz, attitude 50 Hz, local position 10 Hz, sensor_gps 5 Hz, gimbal 10 Hz,
  battery 5 Hz.

For each: ``<fmt>_samples_per_s`` (samples over wall seconds of ``read_telemetry_file``), ``<fmt>_hour_s`` (wall
seconds per hour of flight, goal < 5) and ``<fmt>_hour_cpu_s`` (this process's CPU seconds, less disturbed on a
shared machine). Baselines doing the same reading with the library alone, in the same run, on the same file:
``tlog_vs_mavutil`` (pymavlink's ``mavlink_connection`` + ``recv_match`` over the same messages),
``dataflash_vs_dfreader`` (DFReader's ``recv_match`` over GPS, ATT and MNT, on the first minutes) and
``ulog_vs_pyulog`` (pyulog parsing the same topics): our time over theirs (below 1: faster than the bare library).

Run: .venv/bin/python -m bench.telemetry            (about 2 minutes)
     .venv/bin/python -m bench.telemetry --quick    (1 minute of flight per format, a few seconds)
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import tempfile
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pymavlink import DFReader, mavutil  # noqa: E402
from pyulog import ULog  # noqa: E402

from shared.contracts.common import (  # noqa: E402
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPoint,
    GeoPosition,
    GimbalAttitude,
    VelocityNED,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource  # noqa: E402
from shared.protocols import read_telemetry_file  # noqa: E402
from shared.protocols.dataflash import TYPES as DATAFLASH_TYPES  # noqa: E402
from shared.protocols.dataflash import python_indexer  # noqa: E402
from shared.protocols.dataflash_write import DataFlashWriter  # noqa: E402
from shared.protocols.dji_srt import SrtRecord  # noqa: E402
from shared.protocols.dji_srt_write import SrtVariant, write_srt  # noqa: E402
from shared.protocols.klv_telemetry import telemetry_to_local_set  # noqa: E402
from shared.protocols.mavlink_encode import MavlinkEncoder  # noqa: E402
from shared.protocols.mavlink_framing import tlog_record  # noqa: E402
from shared.protocols.rotations import quat_from_ypr  # noqa: E402
from shared.protocols.sample import to_unix_us  # noqa: E402
from shared.protocols.st0601 import encode_local_set  # noqa: E402
from shared.protocols.ulog import TOPICS as ULOG_TOPICS  # noqa: E402
from shared.protocols.ulog_write import UlogWriter  # noqa: E402

logger = logging.getLogger("bench.telemetry")

T0 = datetime(2025, 5, 14, 9, 0, tzinfo=UTC)
HOUR_S = 3600.0
QUICK_S = 60.0
BASELINE_S = 300.0
"""DFReader's per-message reading takes minutes for an hour: its baseline reads this much of the flight."""
LEAP_S = 18
GPS_EPOCH = datetime(1980, 1, 6, tzinfo=UTC)


def _state(s: float) -> tuple[float, float, float, float, float, float]:
    """(lat, lon, alt MSL, yaw, pitch, roll) of a UAV flying a 1.2 km circle at 12 m/s."""
    angle = s * 12.0 / 600.0
    lat = 38.1 + (600.0 / 111_320.0) * math.sin(angle)
    lon = 23.8 + (600.0 / 87_600.0) * math.cos(angle)
    yaw = (math.degrees(-angle) + 180.0) % 360.0
    return lat, lon, 420.0 + 5.0 * math.sin(s / 60.0), yaw, -3.0 + math.sin(s / 7.0), 8.0 * math.sin(s / 11.0)


def _sample(s: float, corners: bool = False) -> Telemetry:
    lat, lon, alt, yaw, pitch, roll = _state(s)
    t = T0 + timedelta(seconds=s)
    extra: dict[str, object] = {}
    if corners:
        d = 0.0012
        extra = {
            "frame_center": GeoPosition(lat=lat - 0.002, lon=lon, alt_m=230.0, alt_ref=AltitudeReference.MSL),
            "frame_corners": [GeoPoint(lat=lat - 0.002 + a * d, lon=lon + b * d) for a, b in CORNERS],
            "slant_range_m": 310.0,
            "target_width_m": 205.0,
        }
    return Telemetry(
        id=f"b{s}",
        asset="uav1",
        sample_time=t,
        source=TelemetrySource.SIM,
        position=GeoPosition(lat=lat, lon=lon, alt_m=alt, alt_ref=AltitudeReference.MSL),
        platform=Attitude(yaw_deg=yaw, pitch_deg=pitch, roll_deg=roll),
        gimbal=GimbalAttitude(yaw_deg=10.0, pitch_deg=-45.0, roll_deg=0.0, frame=AngleFrame.PLATFORM),
        camera=CameraState(hfov_deg=48.0, vfov_deg=27.0),
        velocity=VelocityNED(north=1.0, east=12.0, down=0.1),
        **extra,
    )


CORNERS = [(1, -1), (1, 1), (-1, 1), (-1, -1)]


def write_srt_file(path: Path, seconds: float) -> None:
    """DJI enterprise cues, one per frame at 30 fps."""
    records = []
    for k in range(round(seconds * 30)):
        s = k / 30.0
        lat, lon, alt, yaw, _, _ = _state(s)
        records.append(
            SrtRecord(
                line=0,
                start_s=s,
                end_s=s + 1 / 30,
                clock=(T0 + timedelta(seconds=s)).replace(tzinfo=None),
                lat=lat,
                lon=lon,
                rel_alt_m=alt - 230.0,
                abs_alt_m=alt,
                gimbal_ypr=(yaw, -45.0, 0.0),
                zoom=2.0,
            )
        )
    path.write_text(write_srt(records, SrtVariant.BRACKET_GIMBAL))


def write_tlog_file(path: Path, seconds: float) -> None:
    """MAVLink at 10 Hz with the housekeeping messages of a real link."""
    enc = MavlinkEncoder()
    link = mavutil.mavlink.MAVLink(None, 1, 1)
    with path.open("wb") as out:
        for k in range(round(seconds * 10)):
            s = k / 10.0
            boot_ms = 60_000 + k * 100
            utc_us = to_unix_us(T0 + timedelta(seconds=s))
            frames = enc.telemetry_frames(_sample(s), boot_ms)
            frames.append(bytes(link.vfr_hud_encode(12.0, 12.0, 90, 50, 420.0, 0.1).pack(link)))
            if k % 10 == 0:
                frames.append(enc.system_time(boot_ms, time_unix_us=utc_us))
                frames.append(bytes(link.heartbeat_encode(2, 3, 81, 4, 4).pack(link)))
                frames.append(bytes(link.sys_status_encode(0, 0, 0, 500, 16000, 900, 80, 0, 0, 0, 0, 0, 0).pack(link)))
            for j, frame in enumerate(frames):
                out.write(tlog_record(frame, utc_us + 3_000 + 100 * j))


def write_klv_file(path: Path, seconds: float) -> None:
    """ST 0601 packets at 30 Hz with frame centre and corners."""
    with path.open("wb") as out:
        for k in range(round(seconds * 30)):
            out.write(encode_local_set(telemetry_to_local_set(_sample(k / 30.0, corners=True))))


def _gps_week_ms(t: datetime) -> tuple[int, int]:
    week, rest = divmod(t + timedelta(seconds=LEAP_S) - GPS_EPOCH, timedelta(weeks=1))
    return week, round(rest.total_seconds() * 1000)


def write_dataflash_file(path: Path, seconds: float) -> None:
    """ArduPilot rates: GPS 10 Hz, ATT 25 Hz, MNT 10 Hz, IMU 50 Hz, BARO 10 Hz."""
    with path.open("wb") as out:
        w = DataFlashWriter(out)
        w.write("MSG", 0, "ArduCopter V4.5.7 (bench)")
        for k in range(round(seconds * 50)):
            s = k / 50.0
            t_us = 60_000_000 + k * 20_000
            lat, lon, alt, yaw, pitch, roll = _state(s)
            w.write("IMU", t_us, 0, 400, 0.01, 0.02, 0.03, 0.1, 0.2, -9.8, 0, 0, 25.0, 1, 1, 400, 400)
            if k % 2 == 0:
                w.write("ATT", t_us + 100, 0.0, roll, 0.0, pitch, 0.0, yaw, 0.0, 0.0, 0)
            if k % 5 == 0:
                week, ms = _gps_week_ms(T0 + timedelta(seconds=s))
                w.write("GPS", t_us + 200, 0, 3, ms, week, 14, 0.7, lat, lon, alt, 12.0, 90.0, -0.1, 0.0, 1)
                w.write("MNT", t_us + 300, 0, 0.0, 0.0, -45.0, -45.0, 10.0, 10.0, yaw + 10.0, yaw + 10.0)
                w.write("BARO", t_us + 400, 0, alt - 230.0, alt, 101000.0, 25.0, 0.1, 1000, 0.0, 25.0, 1)


def write_ulog_file(path: Path, seconds: float) -> None:
    """PX4 rates: global position 10 Hz, attitude 50 Hz, local position 10 Hz, GPS 5 Hz, gimbal 10 Hz."""
    with path.open("wb") as out:
        w = UlogWriter(out, start_us=1_000_000)
        w.info("sys_name", "PX4")
        for k in range(round(seconds * 50)):
            s = k / 50.0
            t = 60_000_000 + k * 20_000
            lat, lon, alt, yaw, pitch, roll = _state(s)
            w.write("vehicle_attitude", [t, t, *quat_from_ypr(yaw, pitch, roll), 0, 0, 0, 0, 0])
            if k % 5 == 0:
                w.write("vehicle_global_position", [t, t, lat, lon, alt, alt + 35.0, 0, 1, 2, 0, 0, 0, False, False])
                w.write("vehicle_local_position", [t + 100, 0, 0, 0, 1.0, 12.0, 0.1, 38.1, 23.8, 230.0, 0.0])
                gimbal = quat_from_ypr(yaw + 10.0, -45.0, 0.0)
                w.write("gimbal_device_attitude_status", [t + 200, 1, 154, 64, *gimbal, 0, 0, 0, 0, 0.0, 0.0, 0])
            if k % 10 == 0:
                utc = to_unix_us(T0 + timedelta(seconds=s))
                lat_i, lon_i = round(lat * 1e7), round(lon * 1e7)
                w.write("sensor_gps", [t + 300, utc, lat_i, lon_i, round(alt * 1e3), 0, 12.0, 1.0, 12.0, 0.1, 3, 14])
                w.write("battery_status", [t + 400, 16.0, 9.0, 0.7])


WRITERS: dict[str, Callable[[Path, float], None]] = {
    "srt": write_srt_file,
    "tlog": write_tlog_file,
    "klv": write_klv_file,
    "dataflash": write_dataflash_file,
    "ulog": write_ulog_file,
}


def _timed(work: Callable[[], int]) -> tuple[int, float, float]:
    """(result, wall seconds, CPU seconds) of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = work()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def _ours(path: Path) -> int:
    samples, problems = read_telemetry_file(path)
    damaged = [str(p) for p in problems if p.is_damage]
    if damaged:
        raise RuntimeError(f"{path.name}: the generated file reads as damaged: {damaged[:3]}")
    return len(samples)


def _mavutil(path: Path) -> int:
    log = mavutil.mavlink_connection(str(path))
    wanted = ["ATTITUDE", "GLOBAL_POSITION_INT", "GIMBAL_DEVICE_ATTITUDE_STATUS", "CAMERA_FOV_STATUS", "SYSTEM_TIME"]
    count = 0
    while (msg := log.recv_match(type=wanted)) is not None:
        count += msg.get_type() == "GLOBAL_POSITION_INT"
    log.close()
    return count


def _dfreader(path: Path) -> int:
    with python_indexer():
        log = DFReader.DFReader_binary(str(path))
    count = 0
    while (msg := log.recv_match(type=DATAFLASH_TYPES)) is not None:
        count += msg.get_type() == "GPS"
    log.close()
    return count


def _pyulog(path: Path) -> int:
    log = ULog(str(path), ULOG_TOPICS)
    return sum(len(d.data["timestamp"]) for d in log.data_list if d.name == "vehicle_global_position")


BASELINES = {"tlog": "tlog_vs_mavutil", "ulog": "ulog_vs_pyulog", "dataflash": "dataflash_vs_dfreader"}
KEYS = (
    "flight_s",
    *(f"{fmt}_{name}" for fmt in WRITERS for name in ("samples", "file_mb", "samples_per_s", "hour_s", "hour_cpu_s")),
    *BASELINES.values(),
    "quick",
)
"""The keys of the JSON object this bench prints (every format measured)."""


def measure(folder: Path, seconds: float, formats: list[str]) -> dict[str, float | int]:
    """Write and read one file per format; the figures of the module docstring."""
    out: dict[str, float | int] = {"flight_s": seconds}
    hours = seconds / HOUR_S
    for fmt in formats:
        path = folder / f"flight.{fmt}"
        WRITERS[fmt](path, seconds)
        count, wall, cpu = _timed(lambda p=path: _ours(p))  # type: ignore[misc]
        out[f"{fmt}_samples"] = count
        out[f"{fmt}_file_mb"] = round(path.stat().st_size / 1e6, 1)
        out[f"{fmt}_samples_per_s"] = round(count / wall)
        out[f"{fmt}_hour_s"] = round(wall / hours, 2)
        out[f"{fmt}_hour_cpu_s"] = round(cpu / hours, 2)
        logger.info("%s: %d samples, %.2f s wall, %.2f s CPU", fmt, count, wall, cpu)
        if fmt == "tlog":
            _, base_wall, _ = _timed(lambda p=path: _mavutil(p))  # type: ignore[misc]
            out[BASELINES[fmt]] = round(wall / base_wall, 3)
        elif fmt == "ulog":
            _, base_wall, _ = _timed(lambda p=path: _pyulog(p))  # type: ignore[misc]
            out[BASELINES[fmt]] = round(wall / base_wall, 3)
        elif fmt == "dataflash":
            short = folder / "baseline.bin"
            part = min(seconds, BASELINE_S)
            write_dataflash_file(short, part)
            n_ours, ours_wall, _ = _timed(lambda p=short: _ours(p))  # type: ignore[misc]
            n_base, base_wall, _ = _timed(lambda p=short: _dfreader(p))  # type: ignore[misc]
            if n_ours != n_base:
                raise RuntimeError(f"DataFlash: {n_ours} samples read, DFReader counts {n_base} GPS messages")
            out[BASELINES[fmt]] = round(ours_wall / base_wall, 3)
    return out


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark and print one JSON object."""
    parser = argparse.ArgumentParser(prog="python -m bench.telemetry", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_S:g} s of flight per format instead of an hour")
    parser.add_argument("--only", nargs="+", choices=sorted(WRITERS), help="formats to measure (default: all)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s", stream=sys.stderr)
    formats = args.only or list(WRITERS)
    with tempfile.TemporaryDirectory() as tmp:
        result = measure(Path(tmp), QUICK_S if args.quick else HOUR_S, formats)
    result["quick"] = bool(args.quick)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
