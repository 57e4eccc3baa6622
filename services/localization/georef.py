"""Where the platform's localization puts a telemetry sample's image, beside where the sensor says it looks.

For each sample the image centre, the four image corners and any chosen pixels are ray-cast to the ground
by the service's own code (``poses.camera_pose``: platform heading/pitch/roll, then the gimbal or the ST 0601
sensor relative azimuth/elevation/roll; ``cameras.CameraModels``; ``shared.geometry.ground``). Where the
sample reports a frame centre and corners (MISB ST 0601 tags 23-25, 26-33 / 82-89), the distance between
the two is given, in metres and as a fraction of the slant range. Operational sensors are self-consistent
(their slant range matches the distance from the sensor to their frame centre to within a metre), so a
large distance means the conventions or the pose differ, not the sensor's arithmetic.
"""

from __future__ import annotations

import logging
import math
import statistics
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from services.localization.cameras import CameraModels, UnknownCamera
from services.localization.config import LocalizationSettings
from services.localization.poses import UnusablePose, camera_pose, ellipsoidal_height
from services.localization.surfaces import Grounds, NoGround
from shared.contracts.common import AltitudeReference, GeoPosition, Pose
from shared.contracts.frames import FrameRef, PoseQuality
from shared.contracts.telemetry import Telemetry
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ecef, geodetic_to_enu
from shared.geometry.ground import pixels_to_ground
from shared.geometry.surface import EllipsoidHeight, Surface

logger = logging.getLogger(__name__)

GroundChoice = Literal["reported", "configured"]
Pixel = tuple[float, float]
CORNER_NAMES = ("upper_left", "upper_right", "lower_right", "lower_left")
"""ST 0601's corner order: points 1 to 4."""


@dataclass(frozen=True)
class GeorefSetup:
    """How to georeference the samples of one file."""

    settings: LocalizationSettings
    camera: str
    width: int | None = None
    """Image width (px); None: 1920, the height from the reported field of view's aspect."""
    height: int | None = None
    pixels: tuple[Pixel, ...] = ()
    ground: GroundChoice = "configured"
    """``reported``: a level ground at each sample's reported frame-centre elevation; ``configured``: the
    localization settings' ground of the camera (an ellipsoid height, home offset or height grid)."""


@dataclass(frozen=True)
class GroundPoint:
    """A ground point: WGS84 latitude, longitude, ellipsoidal height (None when a reported corner has none)."""

    lat: float
    lon: float
    h: float | None = None


@dataclass(frozen=True)
class Comparison:
    """A point as the platform's localization places it, and as the sensor reports it."""

    platform: GroundPoint | None
    reported: GroundPoint | None
    distance_m: float | None
    """Horizontal distance between the two (m)."""


@dataclass
class SampleGeoref:
    """One sample's georeferencing."""

    sample_time: str
    width: int
    height: int
    centre: Comparison | None = None
    corners: list[Comparison] = field(default_factory=list)
    pixels: list[tuple[Pixel, GroundPoint | None]] = field(default_factory=list)
    slant_range_m: float | None = None
    """Reported by the sensor."""
    platform_range_m: float | None = None
    """From the sensor to the platform's centre point."""
    self_consistency_m: float | None = None
    """|reported slant range - distance from the sensor to the reported frame centre|."""
    refused: str | None = None
    """Why nothing could be computed."""

    @property
    def centre_fraction(self) -> float | None:
        """Centre distance over the reported slant range."""
        if self.centre is None or self.centre.distance_m is None or not self.slant_range_m:
            return None
        return self.centre.distance_m / self.slant_range_m

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready view."""

        def point(p: GroundPoint | None) -> dict[str, float | None] | None:
            return None if p is None else {"lat": p.lat, "lon": p.lon, "h": p.h}

        def comparison(c: Comparison | None) -> dict[str, Any] | None:
            if c is None:
                return None
            return {"platform": point(c.platform), "reported": point(c.reported), "distance_m": c.distance_m}

        return {
            "sample_time": self.sample_time,
            "image": [self.width, self.height],
            "centre": comparison(self.centre),
            "centre_fraction_of_slant_range": self.centre_fraction,
            "corners": {name: comparison(c) for name, c in zip(CORNER_NAMES, self.corners, strict=False)},
            "pixels": [{"pixel": list(px), "ground": point(g)} for px, g in self.pixels],
            "slant_range_m": self.slant_range_m,
            "platform_range_m": self.platform_range_m,
            "self_consistency_m": self.self_consistency_m,
            "refused": self.refused,
        }


def image_size(sample: Telemetry, width: int | None, height: int | None) -> tuple[int, int]:
    """The image size: as given, else 1920 wide with the height from the reported fields of view."""
    w = width or 1920
    if height is not None:
        return w, height
    camera = sample.camera
    if camera is not None and camera.hfov_deg and camera.vfov_deg:
        ratio = math.tan(math.radians(camera.vfov_deg) / 2) / math.tan(math.radians(camera.hfov_deg) / 2)
        return w, max(1, round(w * ratio))
    return w, round(w * 9 / 16)


def _horizontal_m(a: GroundPoint, b: GroundPoint) -> float:
    east, north, _ = geodetic_to_enu(b.lat, b.lon, 0.0, LocalOrigin(a.lat, a.lon, 0.0))[0]
    return float(math.hypot(east, north))


def _ellipsoidal(position: GeoPosition, asset: str, settings: LocalizationSettings) -> float:
    return ellipsoidal_height(Pose(position=position), asset, settings)


class Georeferencer:
    """Georeferences samples with the localization service's pose, camera and ground code."""

    def __init__(self, setup: GeorefSetup) -> None:
        self.setup = setup
        self.cameras = CameraModels(setup.settings)
        self.grounds = Grounds(setup.settings)

    def _surface(self, sample: Telemetry) -> Surface:
        if self.setup.ground == "reported":
            centre = sample.frame_center
            if centre is None:
                raise NoGround("the sample reports no frame centre for --ground reported")
            return EllipsoidHeight(_ellipsoidal(centre, sample.asset, self.setup.settings))
        surface, _ = self.grounds.surface(sample.asset, self.setup.camera)
        return surface

    def sample(self, seq: int, sample: Telemetry) -> SampleGeoref:
        """The georeferencing of one sample (``refused`` says why when it cannot be done)."""
        width, height = image_size(sample, self.setup.width, self.setup.height)
        result = SampleGeoref(sample.sample_time.isoformat(), width, height, slant_range_m=sample.slant_range_m)
        frame = FrameRef(
            asset=sample.asset,
            camera=self.setup.camera,
            seq=seq,
            capture_time=sample.sample_time,
            width=width,
            height=height,
            pose=sample.pose(),
            pose_quality=PoseQuality.INTERPOLATED,
            pose_age_s=0.0,
        )
        try:
            pose = camera_pose(frame, self.setup.settings)
            intrinsics = self.cameras.intrinsics(frame)
            surface = self._surface(sample)
            sensor_h = ellipsoidal_height(frame.pose, sample.asset, self.setup.settings)  # type: ignore[arg-type]
            reported_centre = self._reported_centre(sample)
        except (UnusablePose, UnknownCamera, NoGround) as exc:
            result.refused = str(exc)
            return result
        centre = ((width - 1) / 2.0, (height - 1) / 2.0)
        corners = [(-0.5, -0.5), (width - 0.5, -0.5), (width - 0.5, height - 0.5), (-0.5, height - 0.5)]
        pixels = [centre, *corners, *self.setup.pixels]
        fix = pixels_to_ground(pose, intrinsics, np.array(pixels, dtype=np.float64), surface)
        grounds = [
            GroundPoint(float(fix.lat[i]), float(fix.lon[i]), float(fix.h[i])) if fix.valid[i] else None
            for i in range(len(pixels))
        ]
        result.centre = _compare(grounds[0], reported_centre)
        reported_corners = [GroundPoint(c.lat, c.lon) for c in sample.frame_corners or []]
        result.corners = [_compare(grounds[1 + i], reported_corners[i] if reported_corners else None) for i in range(4)]
        result.pixels = list(zip(self.setup.pixels, grounds[5:], strict=True))
        if fix.valid[0]:
            result.platform_range_m = float(fix.range_m[0])
        if reported_centre is not None and reported_centre.h is not None and sample.slant_range_m is not None:
            sensor = geodetic_to_ecef(sample.position.lat, sample.position.lon, sensor_h)[0]
            target = geodetic_to_ecef(reported_centre.lat, reported_centre.lon, reported_centre.h)[0]
            result.self_consistency_m = abs(float(np.linalg.norm(target - sensor)) - sample.slant_range_m)
        return result

    def _reported_centre(self, sample: Telemetry) -> GroundPoint | None:
        centre = sample.frame_center
        if centre is None:
            return None
        h = None
        if centre.alt_ref is not AltitudeReference.HOME or sample.asset in self.setup.settings.homes:
            h = _ellipsoidal(centre, sample.asset, self.setup.settings)
        return GroundPoint(centre.lat, centre.lon, h)


def _compare(platform: GroundPoint | None, reported: GroundPoint | None) -> Comparison:
    distance = None if platform is None or reported is None else _horizontal_m(platform, reported)
    return Comparison(platform, reported, distance)


def summarise(results: list[SampleGeoref]) -> dict[str, Any]:
    """Medians and maxima over the samples: centre and corner distances (m and fraction of slant range)."""

    def stats(values: list[float]) -> dict[str, float] | None:
        if not values:
            return None
        ordered = sorted(values)
        return {
            "median": statistics.median(ordered),
            "p95": ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)],
            "max": ordered[-1],
        }

    done = [r for r in results if r.refused is None]
    centre_m = [r.centre.distance_m for r in done if r.centre is not None and r.centre.distance_m is not None]
    centre_f = [f for r in done if (f := r.centre_fraction) is not None]
    corner_m, corner_f = [], []
    for r in done:
        for c in r.corners:
            if c.distance_m is not None:
                corner_m.append(c.distance_m)
                if r.slant_range_m:
                    corner_f.append(c.distance_m / r.slant_range_m)
    consistency = [r.self_consistency_m for r in done if r.self_consistency_m is not None]
    refusals: dict[str, int] = {}
    for r in results:
        if r.refused is not None:
            refusals[r.refused] = refusals.get(r.refused, 0) + 1
    return {
        "samples": len(results),
        "georeferenced": len(done),
        "refused": refusals,
        "centre_distance_m": stats(centre_m),
        "centre_fraction_of_slant_range": stats(centre_f),
        "corner_distance_m": stats(corner_m),
        "corner_fraction_of_slant_range": stats(corner_f),
        "sensor_self_consistency_m": stats(consistency),
    }
