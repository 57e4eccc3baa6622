"""MAVLink telemetry to normalized samples: a stateful decoder of UDP datagrams or .tlog bytes.

One sample per GLOBAL_POSITION_INT of the chosen system, combined with the latest ATTITUDE,
GIMBAL_DEVICE_ATTITUDE_STATUS and CAMERA_FOV_STATUS that arrived within ``max_age_ms`` before it
(arrival time, since each component counts ``time_boot_ms`` on its own clock); a position with no recent
ATTITUDE (autopilots send positions before the first attitude) is a sample with its attitude unknown.
The sample time is the position's ``time_boot_ms`` moved onto UTC: by SYSTEM_TIME when the autopilot sends a valid one,
otherwise by the smallest (arrival - boot) offset seen so far, which removes transport delay and jitter.
"""

from __future__ import annotations

import logging
import math
import struct
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any, TypeVar

from pydantic import ValidationError
from pymavlink.dialects.v20 import common as mavlink2

from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GimbalAttitude,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Problem, note
from shared.protocols.mavlink_framing import FrameSplitter, TlogSplitter, message_id
from shared.protocols.rotations import level_pitch, ypr_from_quat
from shared.protocols.sample import from_unix_us, sample_id, to_unix_us, validation_detail

logger = logging.getLogger(__name__)

REBOOT_STEP_MS = 5_000
"""A component's boot clock going back by more than this means it rebooted."""
_EARTH = mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
_VEHICLE = mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
_LOCK = mavlink2.GIMBAL_DEVICE_FLAGS_YAW_LOCK
_DECODE_ERRORS = (mavlink2.MAVError, struct.error, ValueError, TypeError, IndexError)


@dataclass(slots=True)
class _Clock:
    """Maps one component's boot time (ms) onto UTC microseconds."""

    last_boot_ms: int | None = None
    min_offset_us: int | None = None
    system_time_offset_us: int | None = None

    def observe(self, boot_ms: int, arrival_us: int) -> bool:
        """Record one message; returns True when the component seems to have rebooted."""
        rebooted = self.last_boot_ms is not None and boot_ms < self.last_boot_ms - REBOOT_STEP_MS
        if rebooted:
            self.min_offset_us = self.system_time_offset_us = None
        self.last_boot_ms = boot_ms
        offset = arrival_us - boot_ms * 1000
        if self.min_offset_us is None or offset < self.min_offset_us:
            self.min_offset_us = offset
        return rebooted

    def utc_us(self, boot_ms: int) -> int:
        """UTC microseconds of a boot time, by the best offset known."""
        offset = self.system_time_offset_us if self.system_time_offset_us is not None else self.min_offset_us
        assert offset is not None
        return boot_ms * 1000 + offset


Row = tuple[int, dict[str, Any]]
"""A sample's byte offset and its fields, before the contract validates them."""
T = TypeVar("T")
Stamped = tuple[int, T]
"""A decoded value with its arrival time (UTC us)."""


@dataclass(slots=True)
class _System:
    """What one MAVLink system has said lately."""

    clocks: dict[int, _Clock] = field(default_factory=dict)
    attitude: Stamped[Attitude] | None = None
    gimbal: Stamped[GimbalAttitude] | None = None
    camera: Stamped[CameraState] | None = None
    camera_attitude: Stamped[GimbalAttitude] | None = None
    gimbal_key: tuple[int, int] | None = None

    def forget(self) -> None:
        """Drop the latest values (after a reboot)."""
        self.attitude = self.gimbal = self.camera = self.camera_attitude = None


def _fresh(entry: Stamped[T] | None, now_us: int, max_age_us: int) -> T | None:
    if entry is None or now_us - entry[0] > max_age_us:
        return None
    return entry[1]


def _earth_gimbal(yaw: float, pitch: float, roll: float) -> GimbalAttitude:
    return GimbalAttitude(yaw_deg=yaw % 360.0, pitch_deg=pitch, roll_deg=roll, frame=AngleFrame.EARTH)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class MavlinkTelemetryDecoder:
    """Feed datagrams (with their arrival time) or .tlog bytes; get normalized samples."""

    def __init__(self, asset: str, *, system_id: int | None = None, max_age_ms: int = 1000) -> None:
        self.asset = asset
        self.system_id = system_id
        self.max_age_us = max_age_ms * 1000
        self._mav = mavlink2.MAVLink(None)
        self._systems: dict[int, _System] = {}
        self._frames = FrameSplitter()
        self._tlog = TlogSplitter()
        self._problems: list[Problem] = []
        self._ignored_systems: set[int] = set()
        self.messages = 0

    @property
    def problems(self) -> list[Problem]:
        """Everything skipped so far, in the order found."""
        return self._frames.problems + self._tlog.problems + self._problems

    def feed_datagram(self, data: bytes, arrival: datetime) -> list[Telemetry]:
        """Samples completed by one datagram (or any chunk of a raw stream) received at ``arrival``."""
        arrival_us = to_unix_us(arrival)
        out: list[Row] = []
        for offset, frame in self._frames.feed(data):
            self._frame(frame, arrival_us, offset, out)
        return self._validated(out)

    def feed_tlog(self, data: bytes) -> list[Telemetry]:
        """Samples completed by a chunk of .tlog bytes."""
        return self._validated(self.tlog_rows(data))

    def tlog_rows(self, data: bytes) -> list[Row]:
        """The (offset, sample fields) completed by a chunk of .tlog bytes, for validation in bulk."""
        out: list[Row] = []
        for offset, stamp, frame in self._tlog.feed(data):
            self._frame(frame, stamp, offset, out)
        return out

    def _validated(self, rows: list[Row]) -> list[Telemetry]:
        samples = []
        for offset, fields in rows:
            try:
                samples.append(Telemetry.model_validate(fields))
            except ValidationError as exc:
                message = f"GLOBAL_POSITION_INT out of range: {validation_detail(exc)}"
                self._problems.append(Problem(message, offset=offset, fmt="mavlink"))
        return samples

    def finish(self) -> None:
        """Report what is cut short at the end of the input."""
        self._frames.finish()
        self._tlog.finish()

    def _frame(self, frame: bytes, arrival_us: int, offset: int, out: list[Row]) -> None:
        if message_id(frame) not in HANDLED_IDS:  # counted, not decoded (nor its CRC checked)
            self.messages += 1
            return
        try:
            msg = self._mav.decode(bytearray(frame))
        except _DECODE_ERRORS as exc:
            self._problems.append(Problem(f"undecodable frame: {exc}", offset=offset, fmt="mavlink"))
            return
        self.messages += 1
        kind = msg.get_type()
        handler = _HANDLERS.get(kind)
        if handler is None:
            return
        sysid = msg.get_srcSystem()
        if self.system_id is None:
            self.system_id = sysid
        if sysid != self.system_id:
            if sysid not in self._ignored_systems:
                self._ignored_systems.add(sysid)
                self._problems.append(
                    note(f"ignoring system {sysid}; reading system {self.system_id}", offset=offset, fmt="mavlink")
                )
            return
        system = self._systems.setdefault(sysid, _System())
        clock = system.clocks.setdefault(msg.get_srcComponent(), _Clock())
        if clock.observe(int(msg.time_boot_ms), arrival_us):
            logger.info("system %d component %d rebooted", sysid, msg.get_srcComponent())
            system.forget()
        fields = handler(self, system, msg, arrival_us, offset)
        if fields is not None:
            out.append((offset, fields))

    def _system_time(self, system: _System, msg: mavlink2.MAVLink_message, arrival_us: int, offset: int) -> None:
        if msg.time_unix_usec > 0:
            clock = system.clocks[msg.get_srcComponent()]
            clock.system_time_offset_us = int(msg.time_unix_usec) - int(msg.time_boot_ms) * 1000

    def _attitude(self, system: _System, msg: mavlink2.MAVLink_message, arrival_us: int, offset: int) -> None:
        if not _finite(msg.yaw, msg.pitch, msg.roll):
            self._problems.append(Problem("ATTITUDE with non-finite angles", offset=offset, fmt="mavlink"))
            return
        yaw, pitch, roll = level_pitch(*(math.degrees(a) for a in (msg.yaw, msg.pitch, msg.roll)))
        system.attitude = (arrival_us, Attitude(yaw_deg=yaw % 360.0, pitch_deg=pitch, roll_deg=roll))

    def _gimbal(self, system: _System, msg: mavlink2.MAVLink_message, arrival_us: int, offset: int) -> None:
        key = (msg.get_srcComponent(), int(getattr(msg, "gimbal_device_id", 0)))
        if system.gimbal_key is None:
            system.gimbal_key = key
        if key != system.gimbal_key:
            return
        try:
            yaw, pitch, roll = ypr_from_quat(tuple(float(c) for c in msg.q))  # type: ignore[arg-type]
        except ValueError:
            self._problems.append(Problem("gimbal status without a valid quaternion", offset=offset, fmt="mavlink"))
            return
        flags = int(msg.flags)
        earth = bool(flags & _EARTH) if flags & (_EARTH | _VEHICLE) else bool(flags & _LOCK)
        if not earth:
            heading = self._heading(system, msg, flags)
            if heading is None:
                return
            yaw += heading
        system.gimbal = (arrival_us, _earth_gimbal(yaw, pitch, roll))

    def _heading(self, system: _System, msg: mavlink2.MAVLink_message, flags: int) -> float | None:
        delta = float(getattr(msg, "delta_yaw", math.nan))
        if flags & (_EARTH | _VEHICLE) and math.isfinite(delta):
            return math.degrees(delta)
        return None if system.attitude is None else system.attitude[1].yaw_deg

    def _camera_fov(self, system: _System, msg: mavlink2.MAVLink_message, arrival_us: int, offset: int) -> None:
        hfov = float(msg.hfov) if _finite(msg.hfov) and 0 < msg.hfov < 180 else None
        vfov = float(msg.vfov) if _finite(msg.vfov) and 0 < msg.vfov < 180 else None
        system.camera = (arrival_us, CameraState(hfov_deg=hfov, vfov_deg=vfov))
        try:
            yaw, pitch, roll = ypr_from_quat(tuple(float(c) for c in msg.q))  # type: ignore[arg-type]
        except ValueError:
            return
        system.camera_attitude = (arrival_us, _earth_gimbal(yaw, pitch, roll))

    def _position(
        self, system: _System, msg: mavlink2.MAVLink_message, arrival_us: int, offset: int
    ) -> dict[str, Any] | None:
        attitude = _fresh(system.attitude, arrival_us, self.max_age_us)
        if attitude is None:
            self._problems.append(
                note("GLOBAL_POSITION_INT without a recent ATTITUDE; attitude unknown", offset=offset, fmt="mavlink")
            )
        if msg.lat == 0 and msg.lon == 0:
            self._problems.append(note("GLOBAL_POSITION_INT without a fix (0, 0)", offset=offset, fmt="mavlink"))
            return None
        clock = system.clocks[msg.get_srcComponent()]
        sample_time = from_unix_us(clock.utc_us(int(msg.time_boot_ms)), fmt="mavlink", offset=offset)
        gimbal = _fresh(system.gimbal, arrival_us, self.max_age_us) or _fresh(
            system.camera_attitude, arrival_us, self.max_age_us
        )
        return {
            "id": sample_id(self.asset, TelemetrySource.MAVLINK, sample_time),
            "asset": self.asset,
            "sample_time": sample_time,
            "source": TelemetrySource.MAVLINK,
            "position": {
                "lat": msg.lat / 1e7,
                "lon": msg.lon / 1e7,
                "alt_m": msg.alt / 1000.0,
                "alt_ref": AltitudeReference.MSL,
            },
            "platform": attitude,
            "gimbal": gimbal,
            "camera": _fresh(system.camera, arrival_us, self.max_age_us),
            "velocity": {"north": msg.vx / 100.0, "east": msg.vy / 100.0, "down": msg.vz / 100.0},
        }


_HANDLERS = {
    "GLOBAL_POSITION_INT": MavlinkTelemetryDecoder._position,
    "ATTITUDE": MavlinkTelemetryDecoder._attitude,
    "GIMBAL_DEVICE_ATTITUDE_STATUS": MavlinkTelemetryDecoder._gimbal,
    "CAMERA_FOV_STATUS": MavlinkTelemetryDecoder._camera_fov,
    "SYSTEM_TIME": MavlinkTelemetryDecoder._system_time,
}
HANDLED_IDS = frozenset(getattr(mavlink2, f"MAVLINK_MSG_ID_{name}") for name in _HANDLERS)
"""Message ids of the handled messages: a frame of any other is skipped before pymavlink decodes it."""
