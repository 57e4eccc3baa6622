"""Value types shared by several payloads: positions, attitudes, boxes, object classes."""

from __future__ import annotations

from enum import StrEnum
from typing import Literal, Self

from pydantic import Field, model_validator

from shared.contracts.base import Model

Degrees = float


class ObjectClass(StrEnum):
    """The platform's object classes; every dataset and detector maps onto these."""

    PERSON = "person"
    VEHICLE = "vehicle"
    VESSEL = "vessel"
    UNKNOWN = "unknown"


class AltitudeReference(StrEnum):
    """What an altitude is measured from."""

    ELLIPSOID = "ellipsoid"
    MSL = "msl"
    HOME = "home"


class AngleFrame(StrEnum):
    """What gimbal angles are measured against: the platform body or the local level (earth) frame."""

    PLATFORM = "platform"
    EARTH = "earth"


class GeoPosition(Model):
    """A WGS84 position."""

    lat: float = Field(ge=-90, le=90, title="Latitude (deg, WGS84)")
    lon: float = Field(ge=-180, le=180, title="Longitude (deg, WGS84)")
    alt_m: float = Field(ge=-1000, le=100_000, title="Altitude (m)")
    alt_ref: AltitudeReference = Field(default=AltitudeReference.ELLIPSOID, title="Altitude reference")


class GeoPoint(Model):
    """A WGS84 point on the ground whose height is not given (a footprint corner, for example)."""

    lat: float = Field(ge=-90, le=90, title="Latitude (deg, WGS84)")
    lon: float = Field(ge=-180, le=180, title="Longitude (deg, WGS84)")


class UtmPosition(Model):
    """A UTM grid position."""

    zone: int = Field(ge=1, le=60, title="UTM zone number")
    hemisphere: Literal["N", "S"] = Field(title="Hemisphere")
    easting: float = Field(title="Easting (m)")
    northing: float = Field(title="Northing (m)")
    epsg: int = Field(title="EPSG code of the zone")


class VelocityNED(Model):
    """A velocity in the local north-east-down frame."""

    north: float = Field(ge=-1000, le=1000, title="North (m/s)")
    east: float = Field(ge=-1000, le=1000, title="East (m/s)")
    down: float = Field(ge=-1000, le=1000, title="Down (m/s)")


class Attitude(Model):
    """Platform attitude: yaw from true north (clockwise), pitch nose-up, roll right-wing-down."""

    yaw_deg: Degrees = Field(ge=-360, le=360, title="Yaw / heading from true north (deg)")
    pitch_deg: Degrees = Field(ge=-90, le=90, title="Pitch, nose up positive (deg)")
    roll_deg: Degrees = Field(ge=-180, le=180, title="Roll, right wing down positive (deg)")


class GimbalAttitude(Model):
    """Gimbal (camera) angles; ``frame`` says whether they are relative to the platform or to the earth."""

    yaw_deg: Degrees = Field(ge=-360, le=360, title="Yaw (deg)")
    pitch_deg: Degrees = Field(ge=-180, le=180, title="Pitch, -90 looks straight down (deg)")
    roll_deg: Degrees = Field(ge=-180, le=180, title="Roll (deg)")
    frame: AngleFrame = Field(default=AngleFrame.PLATFORM, title="Reference frame of the angles")


class CameraState(Model):
    """Zoom and field of view of a camera."""

    zoom: float | None = Field(default=None, ge=1.0, le=200.0, title="Zoom factor (1 = widest; None: not reported)")
    hfov_deg: Degrees | None = Field(default=None, gt=0, lt=180, title="Horizontal field of view (deg)")
    vfov_deg: Degrees | None = Field(default=None, gt=0, lt=180, title="Vertical field of view (deg)")


class Pose(Model):
    """Where a sensor is and where it looks, at one instant."""

    position: GeoPosition = Field(title="Platform position")
    platform: Attitude | None = Field(default=None, title="Platform attitude (None: not reported)")
    gimbal: GimbalAttitude | None = Field(default=None, title="Gimbal attitude (None: camera fixed to the body)")
    camera: CameraState | None = Field(default=None, title="Camera zoom and field of view")
    velocity: VelocityNED | None = Field(default=None, title="Platform velocity")


class BBox(Model):
    """An axis-aligned box in image pixel coordinates (x1, y1 top-left; x2, y2 bottom-right)."""

    x1: float = Field(title="Left (px)")
    y1: float = Field(title="Top (px)")
    x2: float = Field(title="Right (px)")
    y2: float = Field(title="Bottom (px)")

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        # Finite coordinates are the fields' own check (the models' allow_inf_nan=False), before this runs.
        if self.x2 <= self.x1 or self.y2 <= self.y1:
            raise ValueError("box must have x2 > x1 and y2 > y1")
        return self

    @property
    def width(self) -> float:
        """Box width in pixels."""
        return self.x2 - self.x1

    @property
    def height(self) -> float:
        """Box height in pixels."""
        return self.y2 - self.y1

    @property
    def centroid(self) -> tuple[float, float]:
        """The box centre (u, v)."""
        return ((self.x1 + self.x2) / 2, (self.y1 + self.y2) / 2)

    def inside(self, width: int, height: int) -> bool:
        """Whether the box lies inside an image of the given size."""
        return self.x1 >= 0 and self.y1 >= 0 and self.x2 <= width and self.y2 <= height
