"""PX4 ULog (.ulg) onboard logs to normalized samples, read with pyulog.

Read (instance 0 of each topic): ``vehicle_global_position`` (the estimator's position, altitude MSL; the
fixes), ``vehicle_local_position`` (velocity north/east/down), ``vehicle_attitude`` (the body-to-NED
quaternion), ``gimbal_device_attitude_status`` (the gimbal quaternion; yaw in the earth frame or relative
to the vehicle heading, as its flags say, like MAVLink's message of the same name) and ``sensor_gps`` /
``vehicle_gps_position`` for UTC (``time_utc_usec``), and for the fixes when the log has no global
position. All topics share the ``timestamp`` boot clock; see :mod:`shared.protocols.flightlog`.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os

import numpy as np
from pyulog import ULog

from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Problem, ProtocolError, note
from shared.protocols.flightlog import MAX_AGE_US, Angles, Fixes, FloatArray, assemble, nearest, utc_offset_us
from shared.protocols.rotations import ypr_from_quat_arrays

logger = logging.getLogger(__name__)

MAGIC = b"ULog\x01\x12\x35"
TOPICS = [
    "vehicle_global_position",
    "vehicle_local_position",
    "vehicle_attitude",
    "gimbal_device_attitude_status",
    "sensor_gps",
    "vehicle_gps_position",
]
GPS_3D_FIX = 3
YAW_LOCK, YAW_IN_VEHICLE_FRAME, YAW_IN_EARTH_FRAME = 16, 32, 64
"""``gimbal_device_attitude_status.device_flags`` bits (MAVLink GIMBAL_DEVICE_FLAGS)."""

Topic = dict[str, FloatArray]


QUATERNION = {"q[0]", "q[1]", "q[2]", "q[3]"}
REQUIRED = {
    "vehicle_global_position": {"timestamp", "lat", "lon", "alt"},
    "vehicle_local_position": {"timestamp", "vx", "vy", "vz"},
    "vehicle_attitude": {"timestamp"} | QUATERNION,
    "gimbal_device_attitude_status": {"timestamp"} | QUATERNION,
    "sensor_gps": {"timestamp"},
    "vehicle_gps_position": {"timestamp"},
}
"""Fields a topic must have to be read (a log whose format lacks them has the topic left out, as damage)."""


def _topics(log: ULog, problems: list[Problem]) -> dict[str, Topic]:
    out: dict[str, Topic] = {}
    for data in log.data_list:
        if data.multi_id != 0:
            continue
        missing = REQUIRED.get(data.name, set()) - data.data.keys()
        if missing:
            problems.append(Problem(f"{data.name} lacks {', '.join(sorted(missing))}; not read", fmt="ulog"))
            continue
        out[data.name] = {k: np.asarray(v) for k, v in data.data.items()}
    return out


def _column(topic: Topic, *names: str) -> FloatArray | None:
    for name in names:
        if name in topic:
            return topic[name].astype(np.float64)
    return None


def _gps(topics: dict[str, Topic]) -> Topic | None:
    return topics.get("sensor_gps") or topics.get("vehicle_gps_position")


def _gps_position(gps: Topic) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Latitude, longitude (deg) and altitude MSL (m) of a GPS topic, in either of PX4's layouts."""
    lat = _column(gps, "latitude_deg")
    if lat is not None:
        lon, alt = _column(gps, "longitude_deg"), _column(gps, "altitude_msl_m")
        assert lon is not None and alt is not None
        return lat, lon, alt
    lat, lon, alt = _column(gps, "lat"), _column(gps, "lon"), _column(gps, "alt")
    if lat is None or lon is None or alt is None:
        raise ProtocolError("GPS topic without a position", fmt="ulog")
    return lat / 1e7, lon / 1e7, alt / 1000.0


def _velocity(topics: dict[str, Topic], t_us: np.ndarray, fallback: Topic | None) -> tuple[FloatArray, ...]:
    nan = np.full(len(t_us), np.nan)
    local = topics.get("vehicle_local_position")
    if local is not None and {"vx", "vy", "vz"} <= local.keys():
        index = nearest(local["timestamp"].astype(np.int64), t_us, MAX_AGE_US)
        return tuple(np.where(index >= 0, local[c].astype(np.float64)[index], np.nan) for c in ("vx", "vy", "vz"))
    if fallback is not None and "vel_n_m_s" in fallback:
        return tuple(fallback[c].astype(np.float64) for c in ("vel_n_m_s", "vel_e_m_s", "vel_d_m_s"))
    return nan, nan, nan


def _fixes(topics: dict[str, Topic], problems: list[Problem]) -> Fixes | None:
    gps = _gps(topics)
    offset = None
    if gps is not None and "time_utc_usec" in gps:
        valid = gps["time_utc_usec"] > 0
        sampled = gps.get("timestamp_sample")  # when the fix was taken, in newer PX4; else when it was received
        boot = sampled if sampled is not None and (sampled[valid] > 0).all() else gps["timestamp"]
        offset = utc_offset_us(boot[valid].astype(np.int64), gps["time_utc_usec"][valid].astype(np.int64))
    if offset is None:
        problems.append(note("no GPS time in the log; sample times are boot times from 1970-01-01", fmt="ulog"))
        offset = 0
    position = topics.get("vehicle_global_position")
    if position is not None:
        t_us = position["timestamp"].astype(np.int64)
        lat, lon, alt = position["lat"].astype(np.float64), position["lon"].astype(np.float64), position["alt"]
        fallback = None
    elif gps is not None:
        fixed = gps["fix_type"] >= GPS_3D_FIX if "fix_type" in gps else np.ones(len(gps["timestamp"]), dtype=bool)
        gps = {k: v[fixed] for k, v in gps.items()}
        t_us = gps["timestamp"].astype(np.int64)
        lat, lon, alt = _gps_position(gps)
        fallback = gps
    else:
        problems.append(note("no position topic in the log (vehicle_global_position, sensor_gps)", fmt="ulog"))
        return None
    vn, ve, vd = _velocity(topics, t_us, fallback)
    return Fixes(
        boot_us=t_us, utc_us=t_us + offset, lat=lat, lon=lon, alt_m=alt.astype(np.float64), vn=vn, ve=ve, vd=vd
    )


def _quaternion_angles(topic: Topic) -> tuple[FloatArray, FloatArray, FloatArray]:
    w, x, y, z = (topic[f"q[{i}]"].astype(np.float64) for i in range(4))
    return ypr_from_quat_arrays(w, x, y, z)


def _attitude(topics: dict[str, Topic]) -> Angles | None:
    att = topics.get("vehicle_attitude")
    if att is None or "q[0]" not in att:
        return None
    yaw, pitch, roll = _quaternion_angles(att)
    return Angles(att["timestamp"].astype(np.int64), yaw, pitch, roll)


def _gimbal(topics: dict[str, Topic]) -> Angles | None:
    gim = topics.get("gimbal_device_attitude_status")
    if gim is None or "q[0]" not in gim:
        return None
    yaw, pitch, roll = _quaternion_angles(gim)
    flags = gim["device_flags"].astype(np.int64) if "device_flags" in gim else np.zeros(len(yaw), dtype=np.int64)
    framed = (flags & (YAW_IN_EARTH_FRAME | YAW_IN_VEHICLE_FRAME)) != 0
    earth = np.where(framed, (flags & YAW_IN_EARTH_FRAME) != 0, (flags & YAW_LOCK) != 0)
    return Angles(gim["timestamp"].astype(np.int64), yaw, pitch, roll, yaw_relative=~earth)


class _WatchedFile:
    """The log file as pyulog reads it, noting a read cut short by the end of the file (a message cut short)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self._file = open(path, "rb")  # noqa: SIM115 - closed by pyulog, or by read_ulog
        self.cut_at: int | None = None

    def read(self, size: int = -1) -> bytes:
        start = self._file.tell()
        data = self._file.read(size)
        if 0 < len(data) < size and self.cut_at is None:
            self.cut_at = start
        return data

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._file.seek(offset, whence)

    def tell(self) -> int:
        return self._file.tell()

    def close(self) -> None:
        self._file.close()


def read_ulog(path: str | os.PathLike[str], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    """Samples and problems of a ULog file (a file that is none is one damage problem, no sample)."""
    try:
        return _read(path, asset)
    except ProtocolError as exc:
        return [], [exc.to_problem()]


def _read(path: str | os.PathLike[str], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    with open(path, "rb") as handle:
        if handle.read(len(MAGIC)) != MAGIC:
            raise ProtocolError("not a ULog file (no ULog header)", offset=0, fmt="ulog")
    printed = io.StringIO()
    watched = _WatchedFile(path)
    try:
        with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
            log = ULog(watched, TOPICS)
    except Exception as exc:  # pyulog raises what its parsing meets; none may escape a reader
        raise ProtocolError(f"unreadable ULog file: {exc}", offset=0, fmt="ulog") from exc
    finally:
        watched.close()
    lines = [line.strip() for line in printed.getvalue().splitlines() if line.strip()]
    problems = [Problem(f"pyulog: {line}", fmt="ulog") for line in lines]
    if log.file_corruption and not problems:
        problems.append(Problem("the file is damaged: pyulog skipped to the next sync or stopped early", fmt="ulog"))
    if watched.cut_at is not None and not log.file_corruption:
        problems.append(Problem("last message cut short", offset=watched.cut_at, fmt="ulog"))
    if log.dropouts:
        total = sum(d.duration for d in log.dropouts)
        problems.append(note(f"{len(log.dropouts)} logging dropouts ({total} ms in all) recorded", fmt="ulog"))
    topics = _topics(log, problems)
    try:
        fixes = _fixes(topics, problems)
        if fixes is None:
            return [], problems
        attitude, gimbal = _attitude(topics), _gimbal(topics)
    except (KeyError, ValueError, TypeError, IndexError) as exc:  # a field of an unexpected type or shape
        raise ProtocolError(f"unusable ULog content: {exc!r}", fmt="ulog") from exc
    samples, more = assemble(asset, TelemetrySource.ULOG, "ulog", fixes, attitude, gimbal)
    return samples, problems + more
