"""USV LiDAR scans (binary: header + float32 points) and the fused obstacles.

Wire format of a scan message::

    b"INL1" | uint32 big-endian header length | header JSON (UTF-8) | float32 little-endian points
"""

from __future__ import annotations

import struct
from typing import Self

import numpy as np
from pydantic import AwareDatetime, Field, model_validator

from shared.contracts.base import Message, Model, Name
from shared.contracts.common import GeoPosition, Pose

SCAN_MAGIC = b"INL1"
_LEN = struct.Struct(">I")
MAX_HEADER_BYTES = 64 * 1024
MAX_POINTS = 2_000_000
FIELDS = {"xyz": 3, "xyzi": 4}


class LidarScanHeader(Message):
    """Header of one LiDAR scan: points are in the sensor frame (x forward, y left, z up)."""

    asset: str = Field(min_length=1, max_length=64, title="USV asset name")
    sensor: str = Field(min_length=1, max_length=64, title="LiDAR sensor name")
    seq: int = Field(ge=0, title="Scan sequence number")
    capture_time: AwareDatetime = Field(title="When the scan was captured (UTC)")
    pose: Pose = Field(title="GNSS/IMU pose of the USV at capture time")
    sensor_height_m: float = Field(default=0.0, ge=-10, le=50, title="Sensor height above the waterline (m)")
    n_points: int = Field(ge=0, le=MAX_POINTS, title="Number of points")
    fields: str = Field(default="xyzi", pattern="^(xyz|xyzi)$", title="Per-point float32 fields")


class ObstacleSize(Model):
    """Size of an obstacle's oriented box."""

    length_m: float = Field(ge=0, le=500, title="Length (m)")
    width_m: float = Field(ge=0, le=500, title="Width (m)")
    height_m: float = Field(ge=0, le=100, title="Height (m)")


class Obstacle(Model):
    """One obstacle on the water, reported once however many USVs saw it."""

    obstacle_id: str = Field(min_length=1, max_length=64, title="Obstacle id")
    position: GeoPosition = Field(title="Centre of the obstacle (WGS84)")
    size: ObstacleSize = Field(title="Box size")
    heading_deg: float | None = Field(default=None, ge=0, lt=360, title="Box heading from true north (deg)")
    seen_by: list[Name] = Field(min_length=1, max_length=8, title="USVs whose scans contain it")
    confidence: float = Field(ge=0, le=1, title="Confidence")
    n_points: int = Field(ge=0, title="Points in the fused cluster")


class ObstacleReport(Message):
    """All obstacles found in one pair of scans."""

    group: str = Field(min_length=1, max_length=64, title="USV pair (group) name")
    capture_time: AwareDatetime = Field(title="Capture time of the scan pair (UTC)")
    usvs: list[Name] = Field(min_length=1, max_length=8, title="USVs whose scans were fused")
    obstacles: list[Obstacle] = Field(default_factory=list, max_length=1000, title="Obstacles")
    processing_ms: float | None = Field(default=None, ge=0, title="Pipeline time (ms)")

    @model_validator(mode="after")
    def _unique_ids(self) -> Self:
        ids = [o.obstacle_id for o in self.obstacles]
        if len(ids) != len(set(ids)):
            raise ValueError("obstacle ids must be unique within a report")
        return self


class ScanCodecError(ValueError):
    """A binary scan message that cannot be decoded."""


def encode_scan(header: LidarScanHeader, points: np.ndarray) -> bytes:
    """Pack a header and an (N, 3|4) float32 array into one binary message."""
    width = FIELDS[header.fields]
    pts = np.ascontiguousarray(points, dtype="<f4")
    if pts.ndim != 2 or pts.shape[1] != width or pts.shape[0] != header.n_points:
        raise ScanCodecError(f"points must be ({header.n_points}, {width}), got {pts.shape}")
    head = header.to_json()
    return SCAN_MAGIC + _LEN.pack(len(head)) + head + pts.tobytes()


def decode_scan(payload: bytes) -> tuple[LidarScanHeader, np.ndarray]:
    """Unpack a scan message; raises :class:`ScanCodecError` or ``ValidationError``."""
    if len(payload) < 8 or payload[:4] != SCAN_MAGIC:
        raise ScanCodecError("not an INUS scan message (bad magic)")
    (size,) = _LEN.unpack_from(payload, 4)
    if size > MAX_HEADER_BYTES or 8 + size > len(payload):
        raise ScanCodecError(f"scan header length {size} exceeds the message")
    header = LidarScanHeader.from_json(payload[8 : 8 + size])
    body = memoryview(payload)[8 + size :]
    width = FIELDS[header.fields]
    if len(body) != header.n_points * width * 4:
        raise ScanCodecError(f"scan body has {len(body)} bytes, header says {header.n_points} points")
    points = np.frombuffer(body, dtype="<f4").reshape(header.n_points, width)
    return header, points
