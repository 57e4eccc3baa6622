"""Input preprocessing of one scan: refusing corrupt clouds, own-hull removal and sea-surface removal."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from services.usv_fusion.config import HullBox, SeaFilter
from services.usv_fusion.frames import Placement, transform

logger = logging.getLogger(__name__)


class CorruptScan(ValueError):
    """A scan the pipeline refuses (no points, non-finite values, wrong shape)."""


def check_points(points: NDArray[np.floating]) -> NDArray[np.float32]:
    """The scan's (N, 4) x, y, z, intensity (intensity 0 when absent); raises :class:`CorruptScan`."""
    pts = np.asarray(points)
    if pts.ndim != 2 or pts.shape[1] not in (3, 4):
        raise CorruptScan(f"points must be (N, 3) or (N, 4), got {pts.shape}")
    if pts.shape[0] == 0:
        raise CorruptScan("scan has no points")
    if not np.isfinite(pts).all():
        bad = int((~np.isfinite(pts).all(axis=1)).sum())
        raise CorruptScan(f"scan has {bad} points with NaN or infinite values")
    out = np.zeros((pts.shape[0], 4), dtype=np.float32)
    out[:, : pts.shape[1]] = pts
    return out


@dataclass(frozen=True)
class Filtered:
    """A scan's points above the sea and off the own hull, in the local frame."""

    xyz: NDArray[np.float64]
    intensity: NDArray[np.float32]
    index: NDArray[np.int64]
    """Each kept point's row in the scan."""
    sensor_xy: NDArray[np.float64]
    water_threshold_m: float
    removed_hull: int
    removed_sea: int


def hull_mask(sensor_xyz: NDArray[np.float32], hull: HullBox) -> NDArray[np.bool_]:
    """Points inside the own-hull box (sensor frame)."""
    x, y, z = sensor_xyz[:, 0], sensor_xyz[:, 1], sensor_xyz[:, 2]
    return (
        (x >= hull.x_m[0])
        & (x <= hull.x_m[1])
        & (y >= hull.y_m[0])
        & (y <= hull.y_m[1])
        & (z >= hull.z_m[0])
        & (z <= hull.z_m[1])
    )


def water_threshold(z: NDArray[np.float64], ranges: NDArray[np.float64], sea: SeaFilter) -> float:
    """Height above which a point is kept: grows with the depth of the wave troughs seen near the sensor.

    The lowest points are water (waves hide what lies under them), so their 5th percentile measures how
    rough the sea is whatever else the scan holds.
    """
    lo, hi = sea.sample_range_m
    near = (ranges >= lo) & (ranges <= hi) & (np.abs(z) < 1.5)
    if near.sum() < 20:
        return sea.min_margin_m + sea.base_m
    trough = -float(np.percentile(z[near], 5))
    return max(sea.min_margin_m, sea.base_m + sea.trough_gain * max(trough, 0.0))


def preprocess(points: NDArray[np.float32], placement: Placement, hull: HullBox, sea: SeaFilter) -> Filtered:
    """Remove the own hull and the sea surface; return the rest in the local frame."""
    sensor_xyz = points[:, :3]
    off_hull = ~hull_mask(sensor_xyz, hull)
    kept = points[off_hull]
    local = transform(kept[:, :3], placement.sensor_to_local)
    sensor_xy = placement.sensor_xy
    ranges = np.hypot(local[:, 0] - sensor_xy[0], local[:, 1] - sensor_xy[1])
    threshold = water_threshold(local[:, 2], ranges, sea)
    above = (local[:, 2] > threshold) & (ranges <= sea.max_range_m)
    return Filtered(
        xyz=local[above],
        intensity=kept[above, 3].astype(np.float32),
        index=np.flatnonzero(off_hull)[above],
        sensor_xy=np.asarray(sensor_xy, dtype=np.float64).copy(),
        water_threshold_m=threshold,
        removed_hull=int((~off_hull).sum()),
        removed_sea=int((~above).sum()),
    )
