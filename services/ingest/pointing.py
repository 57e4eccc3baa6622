"""Pointing a camera: gimbal angles (earth frame) towards a WGS84 location or through a pixel, from a pose."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from services.ingest.assets import Ground
from shared.contracts.common import AltitudeReference, AngleFrame, GeoPosition, Pose
from shared.contracts.telemetry import Telemetry
from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ned
from shared.geometry.rotation import Attitude, camera_to_ned

logger = logging.getLogger(__name__)


class PointingError(ValueError):
    """The camera cannot be pointed as asked (no pose, out of the gimbal's reach...)."""


@dataclass(frozen=True, slots=True)
class Aim:
    """Where to look: yaw from true north (deg, [0, 360)), pitch from the horizon (deg, up positive)."""

    yaw_deg: float
    pitch_deg: float
    range_m: float | None = None


def ellipsoid_height(position: GeoPosition, ground: Ground, home_alt_m: float | None = None) -> float:
    """A position's height above the ellipsoid, using the asset's geoid undulation and home height."""
    if position.alt_ref is AltitudeReference.ELLIPSOID:
        return position.alt_m
    if position.alt_ref is AltitudeReference.MSL:
        return position.alt_m + ground.geoid_undulation_m
    home = home_alt_m if home_alt_m is not None else ground.height_m
    return position.alt_m + home


def in_ellipsoid_heights(sample: Telemetry, ground: Ground) -> Telemetry:
    """The sample with heights above the ellipsoid, by the asset's ground: a sea-level or home-relative position
    (and frame centre) raised by the asset's geoid undulation or home, and the asset's ground height as home
    where the sample reports none. Localization and the workstation then read one reference, with no geoid
    model of their own. Idempotent."""
    updates: dict[str, object] = {}
    position = sample.position
    if position.alt_ref is not AltitudeReference.ELLIPSOID:
        height = ellipsoid_height(position, ground, sample.home_alt_m)
        updates["position"] = position.model_copy(update={"alt_m": height, "alt_ref": AltitudeReference.ELLIPSOID})
    centre = sample.frame_center
    if centre is not None and centre.alt_ref is not AltitudeReference.ELLIPSOID:
        height = ellipsoid_height(centre, ground, sample.home_alt_m)
        updates["frame_center"] = centre.model_copy(update={"alt_m": height, "alt_ref": AltitudeReference.ELLIPSOID})
    if sample.home_alt_m is None:
        updates["home_alt_m"] = ground.height_m
    return sample.model_copy(update=updates) if updates else sample


def aim_at(pose: Pose, ground: Ground, lat: float, lon: float, h_ellipsoid: float | None) -> Aim:
    """Earth-frame angles from the camera to a WGS84 point (``None`` height: the asset's ground height)."""
    p = pose.position
    origin = LocalOrigin(p.lat, p.lon, ellipsoid_height(p, ground))
    target_h = ground.height_m if h_ellipsoid is None else h_ellipsoid
    n, e, d = geodetic_to_ned(lat, lon, target_h, origin)[0]
    horizontal = math.hypot(n, e)
    if horizontal < 1e-6 and abs(d) < 1e-6:
        raise PointingError("the target is where the camera is")
    yaw = math.degrees(math.atan2(e, n)) % 360.0
    pitch = math.degrees(math.atan2(-d, horizontal))
    return Aim(yaw_deg=yaw, pitch_deg=pitch, range_m=float(math.sqrt(n * n + e * e + d * d)))


def aim_through_pixel(pose: Pose, intrinsics: Intrinsics, u: float, v: float) -> Aim:
    """Earth-frame angles of the ray through pixel (u, v) of a camera with this pose."""
    if not intrinsics.in_image(np.array([[u, v]]))[0]:
        raise PointingError(f"pixel ({u:.0f}, {v:.0f}) is outside the {intrinsics.width}x{intrinsics.height} image")
    gimbal = pose.gimbal
    if pose.platform is None and (gimbal is None or gimbal.frame is not AngleFrame.EARTH):
        raise PointingError("the pose has no platform attitude to turn a pixel into a direction")
    platform = pose.platform
    body = (
        Attitude(platform.yaw_deg, platform.pitch_deg, platform.roll_deg) if platform is not None else Attitude(0, 0, 0)
    )
    if gimbal is None:
        r = camera_to_ned(body, Attitude(0.0, 0.0, 0.0), "platform")
    else:
        r = camera_to_ned(body, Attitude(gimbal.yaw_deg, gimbal.pitch_deg, gimbal.roll_deg), gimbal.frame.value)
    ray = r @ intrinsics.pixels_to_rays(np.array([[u, v]], dtype=np.float64))[0]
    n, e, d = (float(c) for c in ray)
    return Aim(yaw_deg=math.degrees(math.atan2(e, n)) % 360.0, pitch_deg=math.degrees(math.atan2(-d, math.hypot(n, e))))
