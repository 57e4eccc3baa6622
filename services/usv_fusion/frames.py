"""Frames of the fusion: a local ENU tangent frame, and a scan's sensor-to-local transform from its reported pose."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from shared.contracts.common import Pose as WirePose
from shared.geometry.geodesy import LocalOrigin, enu_to_geodetic, geodetic_to_enu

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


def body_rotation(heading_deg: float, pitch_deg: float, roll_deg: float) -> FloatArray:
    """Body (x forward, y port, z up) to ENU: Rz(90 deg - heading) Ry(-pitch) Rx(roll).

    Heading is compass degrees, pitch positive bow up, roll positive starboard down (the contracts' attitude).
    """
    yaw = math.radians(90.0 - heading_deg)
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(-math.radians(pitch_deg)), math.sin(-math.radians(pitch_deg))
    cr, sr = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class LocalFrame:
    """A local ENU tangent frame whose z = 0 is the mean water surface at ``water_alt_m`` (ellipsoidal)."""

    lat_deg: float
    lon_deg: float
    water_alt_m: float
    _origin: LocalOrigin = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_origin", LocalOrigin(self.lat_deg, self.lon_deg, self.water_alt_m))

    def to_local(self, lat: float, lon: float, alt: float) -> FloatArray:
        """A WGS84 point in this frame (m)."""
        return np.asarray(geodetic_to_enu(lat, lon, alt, self._origin)[0], dtype=np.float64)

    def to_wgs84(self, enu: NDArray[np.floating]) -> FloatArray:
        """(N, 3) local points to (N, 3) latitude, longitude, ellipsoidal height."""
        lat, lon, alt = enu_to_geodetic(np.asarray(enu, dtype=np.float64).reshape(-1, 3), self._origin)
        return np.column_stack([lat, lon, alt])

    @classmethod
    def between(cls, poses: list[WirePose]) -> LocalFrame:
        """A frame at the first pose's position whose water level is the mean of the poses' heights.

        Each pose is the hull reference point at the waterline, so its GNSS height is a sample of the water's.
        """
        first = poses[0].position
        return cls(first.lat, first.lon, float(np.mean([p.position.alt_m for p in poses])))


@dataclass(frozen=True)
class Placement:
    """Where a scan's sensor lies in the local frame under the reported pose."""

    sensor_to_local: FloatArray
    position: FloatArray
    heading_deg: float

    @property
    def sensor_xy(self) -> FloatArray:
        """The sensor's horizontal position (m)."""
        return self.sensor_to_local[:2, 3]


def place(pose: WirePose, sensor_height_m: float, frame: LocalFrame) -> Placement:
    """The sensor-to-local transform of a scan taken at ``pose`` by a LiDAR ``sensor_height_m`` above the hull point.

    Only the horizontal GNSS position is used: the hull reference point is put on the water (z = 0), because
    GNSS heights are far noisier than the LiDAR's own view of the water.
    """
    if pose.platform is None:
        raise ValueError("a scan's pose needs the platform attitude (heading, pitch, roll)")
    att = pose.platform
    position = frame.to_local(pose.position.lat, pose.position.lon, pose.position.alt_m)
    position[2] = 0.0
    rot = body_rotation(att.yaw_deg % 360.0, att.pitch_deg, att.roll_deg)
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = position + rot @ np.array([0.0, 0.0, sensor_height_m])
    return Placement(sensor_to_local=out, position=position, heading_deg=att.yaw_deg % 360.0)


def transform(points: NDArray[np.floating], matrix: FloatArray) -> NDArray[np.float64]:
    """Apply a 4x4 transform to (N, 3) points."""
    pts = np.asarray(points, dtype=np.float64)
    return np.einsum("nj,kj->nk", pts, matrix[:3, :3]) + matrix[:3, 3]


def rigid2d(yaw_rad: float, tx: float, ty: float, about: FloatArray | None = None) -> FloatArray:
    """A 4x4 transform rotating by ``yaw_rad`` about the vertical through ``about`` (xy), then shifting by (tx, ty)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    pivot = np.zeros(2) if about is None else np.asarray(about[:2], dtype=np.float64)
    out[:2, 3] = pivot - out[:2, :2] @ pivot + np.array([tx, ty])
    return out
