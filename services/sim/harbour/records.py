"""What the simulator hands out: poses, scans, ground-truth objects and scan pairs (with JSON records)."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from services.sim.harbour.bodies import rotation
from services.sim.harbour.labels import ObjectKind
from shared.pointcloud import PointCloud

logger = logging.getLogger(__name__)

POINT_BINS: tuple[tuple[str, int], ...] = (("n<=50", 50), ("50<n<=130", 130), ("130<n<=200", 200), ("n>200", 2**31))
"""Point-count bins of the matching benchmark: (name, largest count in the bin)."""


def point_bin(n: int) -> str:
    """The point-count bin of a target seen with ``n`` points."""
    return next(name for name, top in POINT_BINS if n <= top)


def heading_from_yaw(yaw: float) -> float:
    """Compass heading (deg clockwise from north, [0, 360)) of an ENU yaw (rad counter-clockwise from east)."""
    return (90.0 - math.degrees(yaw)) % 360.0


def yaw_from_heading(heading_deg: float) -> float:
    """ENU yaw (rad) of a compass heading (deg)."""
    return math.radians(90.0 - heading_deg)


def _floats(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values).ravel()]


@dataclass(frozen=True)
class Pose:
    """A USV's pose: hull reference point (waterline amidships) in ENU and WGS84, attitude and velocity.

    Heading is compass degrees; pitch is positive bow up; roll is positive starboard down.
    """

    enu: tuple[float, float, float]
    lat_deg: float
    lon_deg: float
    alt_m: float
    heading_deg: float
    pitch_deg: float
    roll_deg: float
    velocity_enu: tuple[float, float, float]

    def matrix(self) -> NDArray[np.float64]:
        """4x4 transform from the body frame (x forward, y port, z up) to ENU."""
        out = np.eye(4)
        out[:3, :3] = rotation(
            yaw_from_heading(self.heading_deg), math.radians(self.pitch_deg), math.radians(self.roll_deg)
        )
        out[:3, 3] = self.enu
        return out

    def record(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "enu": list(self.enu),
            "lat_deg": self.lat_deg,
            "lon_deg": self.lon_deg,
            "alt_m": self.alt_m,
            "heading_deg": self.heading_deg,
            "pitch_deg": self.pitch_deg,
            "roll_deg": self.roll_deg,
            "velocity_enu": list(self.velocity_enu),
        }


@dataclass(frozen=True)
class Scan:
    """One LiDAR revolution of one USV: points in the sensor frame, true and reported pose, mounting."""

    usv: str
    usv_id: int
    t_s: float
    cloud: PointCloud
    true_pose: Pose
    reported_pose: Pose
    body_to_sensor: NDArray[np.float64]
    rays: int
    beams: int

    def sensor_to_enu(self, *, reported: bool = False) -> NDArray[np.float64]:
        """4x4 transform from the sensor frame to ENU under the true (or the reported) pose."""
        pose = self.reported_pose if reported else self.true_pose
        return pose.matrix() @ self.body_to_sensor

    def points_enu(self, *, reported: bool = False) -> NDArray[np.float64]:
        """The scan's points in ENU under the true (or the reported) pose."""
        m = self.sensor_to_enu(reported=reported)
        return self.cloud.xyz.astype(np.float64) @ m[:3, :3].T + m[:3, 3]

    def record(self) -> dict[str, Any]:
        """JSON-ready fields (without the points)."""
        return {
            "usv": self.usv,
            "usv_id": self.usv_id,
            "t_s": self.t_s,
            "points": len(self.cloud),
            "rays": self.rays,
            "beams": self.beams,
            "true_pose": self.true_pose.record(),
            "reported_pose": self.reported_pose.record(),
            "body_to_sensor": [_floats(row) for row in self.body_to_sensor],
        }


@dataclass(frozen=True)
class ObjectTruth:
    """A labelled object at one instant: oriented box (heading only), velocity and points seen per USV."""

    object_id: int
    kind: ObjectKind
    shape: str
    center_enu: tuple[float, float, float]
    size: tuple[float, float, float]
    heading_deg: float
    velocity_enu: tuple[float, float, float]
    center_wgs84: tuple[float, float, float]
    points: dict[str, int]

    def contains(self, points_enu: NDArray[np.float64], margin: float = 0.0) -> NDArray[np.bool_]:
        """Which ENU points lie inside the box grown by ``margin`` on every side."""
        yaw = yaw_from_heading(self.heading_deg)
        c, s = math.cos(yaw), math.sin(yaw)
        rel = np.asarray(points_enu, dtype=np.float64) - np.asarray(self.center_enu)
        local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1], rel[:, 2]])
        return np.all(np.abs(local) <= np.asarray(self.size) / 2 + margin, axis=1)

    def record(self) -> dict[str, Any]:
        """JSON-ready fields, with the point-count bin per USV."""
        return {
            "id": self.object_id,
            "kind": self.kind.value,
            "shape": self.shape,
            "center_enu": list(self.center_enu),
            "size_lwh": list(self.size),
            "heading_deg": self.heading_deg,
            "velocity_enu": list(self.velocity_enu),
            "lat_deg": self.center_wgs84[0],
            "lon_deg": self.center_wgs84[1],
            "alt_m": self.center_wgs84[2],
            "seen_by": {usv: {"points": n, "bin": point_bin(n)} for usv, n in self.points.items() if n > 0},
            "points": dict(self.points),
        }


@dataclass(frozen=True)
class ScanPair:
    """Both USVs' scans taken at the same instant, and the ground truth of every labelled object."""

    seed: int
    index: int
    t_s: float
    sea_state: str
    origin_wgs84: tuple[float, float, float]
    scans: tuple[Scan, Scan]
    objects: tuple[ObjectTruth, ...]

    def scan_of(self, usv: str) -> Scan:
        """The scan of the USV named ``usv``."""
        for scan in self.scans:
            if scan.usv == usv:
                return scan
        raise KeyError(usv)

    def partner_of(self, usv: str) -> ObjectTruth:
        """Ground truth of the other USV, as the USV named ``usv`` sees it."""
        own = self.scan_of(usv).usv_id
        return next(o for o in self.objects if o.kind == ObjectKind.USV and o.object_id != own)

    def record(self) -> dict[str, Any]:
        """JSON-ready fields (without the points)."""
        return {
            "seed": self.seed,
            "pair": self.index,
            "t_s": self.t_s,
            "sea_state": self.sea_state,
            "origin_wgs84": list(self.origin_wgs84),
            "scans": [scan.record() for scan in self.scans],
            "objects": [obj.record() for obj in self.objects],
        }
