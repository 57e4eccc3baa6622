"""Where a simulated ST 0601 sensor says it looks: frame centre, corners, slant range and target width.

A real sensor computes these on board from its own pose and a terrain model. Here they are found from the
camera's forward projection alone: for each image point, the ground point (on the world's terrain) whose
projection ``world_to_pixel`` lands on it, by Newton's method in latitude and longitude. Localization goes
the other way (casting the pixel's ray and marching it to the ground), so comparing the two (``inus
georef``) checks the pose conventions end to end rather than one piece of code against itself.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from services.sim.world.telemetry import TelemetrySample
from shared.contracts.common import AltitudeReference, GeoPoint, GeoPosition
from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ecef, geodetic_to_enu, ned_to_geodetic
from shared.geometry.projection import CameraPose, world_to_pixel
from shared.geometry.surface import HeightGrid, Surface

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
MAX_STEPS = 30
TOLERANCE_PX = 1e-4
STEP_DEG = 1e-7
"""Finite-difference step of the Jacobian (about 1 cm)."""


@dataclass(frozen=True)
class SensorView:
    """What the sensor reports about where it looks (heights above the WGS84 ellipsoid)."""

    centre_lat: float
    centre_lon: float
    centre_h: float
    corners: list[tuple[float, float]]
    """Upper left, upper right, lower right, lower left (ST 0601 points 1-4)."""
    slant_range_m: float
    target_width_m: float

    def contract_fields(self, geoid_undulation_m: float) -> dict[str, object]:
        """The Telemetry fields of this view, heights above mean sea level as ST 0601 carries them."""
        centre = GeoPosition(
            lat=self.centre_lat,
            lon=self.centre_lon,
            alt_m=self.centre_h - geoid_undulation_m,
            alt_ref=AltitudeReference.MSL,
        )
        return {
            "frame_center": centre,
            "frame_corners": [GeoPoint(lat=lat, lon=lon) for lat, lon in self.corners],
            "slant_range_m": self.slant_range_m,
            "target_width_m": self.target_width_m,
        }


class OffTerrain(ValueError):
    """An image point that does not meet the terrain (above the horizon, or off the height grid)."""


def _heights(ground: Surface, lat: FloatArray, lon: FloatArray) -> FloatArray:
    if isinstance(ground, HeightGrid):
        return ground.height_at(lat, lon)
    return np.full(lat.shape, ground.height)


def _start(pose: CameraPose, intrinsics: Intrinsics, pixels: FloatArray, ground: Surface) -> tuple[FloatArray, ...]:
    """A first guess: the pixel's direction continued to a level plane at the terrain height below the camera."""
    below = float(_heights(ground, np.array([pose.lat]), np.array([pose.lon]))[0])
    rays = intrinsics.pixels_to_rays(pixels) @ pose.R_cam_to_ned.T
    depth = pose.h_ellipsoid - below
    if depth <= 0 or np.any(rays[:, 2] <= 1e-3):
        raise OffTerrain("an image corner looks at or above the horizon")
    ned = rays * (depth / rays[:, 2])[:, None]
    lat, lon, _ = ned_to_geodetic(ned, LocalOrigin(pose.lat, pose.lon, pose.h_ellipsoid))
    return lat, lon


def ground_points(pose: CameraPose, intrinsics: Intrinsics, pixels: FloatArray, ground: Surface) -> FloatArray:
    """(N, 3) lat, lon, ellipsoidal height of the terrain points that project onto ``pixels``."""
    lat, lon = _start(pose, intrinsics, pixels, ground)
    for _ in range(MAX_STEPS):
        h = _heights(ground, lat, lon)
        if not np.all(np.isfinite(h)):
            raise OffTerrain("an image point falls off the height grid")
        uv, ok = world_to_pixel(pose, intrinsics, lat, lon, h)
        if not ok.all():
            raise OffTerrain("an image point's ground lies behind the camera")
        residual = uv - pixels
        if np.max(np.abs(residual)) < TOLERANCE_PX:
            return np.column_stack([lat, lon, h])
        du_lat, _ = world_to_pixel(pose, intrinsics, lat + STEP_DEG, lon, _heights(ground, lat + STEP_DEG, lon))
        du_lon, _ = world_to_pixel(pose, intrinsics, lat, lon + STEP_DEG, _heights(ground, lat, lon + STEP_DEG))
        jac = np.stack([(du_lat - uv) / STEP_DEG, (du_lon - uv) / STEP_DEG], axis=-1)  # (N, 2 px, 2 deg)
        step = np.linalg.solve(jac, residual[:, :, None])[:, :, 0]
        lat, lon = lat - step[:, 0], lon - step[:, 1]
    raise OffTerrain("the forward projection did not converge")


def reported_pose(sample: TelemetrySample) -> CameraPose:
    """The camera pose a sample reports (what the sensor itself knows, errors included)."""
    r = sample.reported
    return CameraPose.from_platform(r.lat, r.lon, r.h, r.platform, r.gimbal, "platform")


def sensor_view(pose: CameraPose, intrinsics: Intrinsics, ground: Surface) -> SensorView:
    """The frame centre, corners, slant range and target width a sensor at ``pose`` reports."""
    w, h = intrinsics.width, intrinsics.height
    cy = (h - 1) / 2.0
    pixels = np.array(
        [
            ((w - 1) / 2.0, cy),
            (-0.5, -0.5),
            (w - 0.5, -0.5),
            (w - 0.5, h - 0.5),
            (-0.5, h - 0.5),
            (-0.5, cy),
            (w - 0.5, cy),
        ]
    )
    points = ground_points(pose, intrinsics, pixels, ground)
    centre = points[0]
    slant = float(np.linalg.norm(geodetic_to_ecef(*centre)[0] - pose.ecef()))
    left, right = points[5], points[6]
    east, north, _ = geodetic_to_enu(right[0], right[1], right[2], LocalOrigin(left[0], left[1], left[2]))[0]
    return SensorView(
        centre_lat=float(centre[0]),
        centre_lon=float(centre[1]),
        centre_h=float(centre[2]),
        corners=[(float(p[0]), float(p[1])) for p in points[1:5]],
        slant_range_m=slant,
        target_width_m=float(math.hypot(east, north)),
    )
