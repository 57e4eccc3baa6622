"""Typed configuration of the localization service (env prefix ``INUS_LOCALIZATION_``, nested with ``__``)."""

from __future__ import annotations

import logging
import re
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from shared.contracts.common import ObjectClass
from shared.staleness import budget_field

logger = logging.getLogger(__name__)

_CAMERA = re.compile(r"^[A-Za-z0-9_-]{1,64}/[A-Za-z0-9_-]{1,64}$")
_NAME = r"^[A-Za-z0-9_-]{1,64}$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ErrorSigmas(_Strict):
    """1-sigma errors of a camera's pose sources, fed to the first-order error propagation of every fix."""

    gnss_horizontal_m: float = Field(default=1.0, ge=0, le=100, title="GNSS horizontal error per axis (m, 1 sigma)")
    gnss_vertical_m: float = Field(default=1.5, ge=0, le=100, title="GNSS/baro vertical error (m, 1 sigma)")
    attitude_tilt_deg: float = Field(
        default=0.5, ge=0, le=20, title="Camera level error about north and about east (deg, 1 sigma)"
    )
    attitude_heading_deg: float = Field(default=0.5, ge=0, le=20, title="Camera heading error (deg, 1 sigma)")
    timing_s: float = Field(default=0.02, ge=0, le=5, title="Frame-to-pose timing error (s, 1 sigma)")
    pixel_px: float = Field(default=1.0, ge=0, le=100, title="Error of the box's anchor pixel per axis (px, 1 sigma)")


DEFAULT_JITTER = ErrorSigmas(
    gnss_horizontal_m=0.1,
    gnss_vertical_m=0.15,
    attitude_tilt_deg=0.05,
    attitude_heading_deg=0.05,
    timing_s=0.005,
    pixel_px=1.0,
)
"""GNSS and attitude errors wander slowly (their bias moves a track, not its speed); box jitter is white."""


class EllipsoidGround(_Strict):
    """Flat ground at a fixed height above the WGS84 ellipsoid (the paper's predefined ground height)."""

    kind: Literal["ellipsoid"] = Field(title="Ground model")
    height_m: float = Field(ge=-1000, le=10000, title="Ground height above the WGS84 ellipsoid (m)")
    sigma_m: float = Field(default=1.0, ge=0, le=1000, title="Error of that height (m, 1 sigma)")


class HomeGround(_Strict):
    """Flat ground at the asset's home (take-off) height plus an offset; the home comes from ``homes``."""

    kind: Literal["home"] = Field(title="Ground model")
    offset_m: float = Field(default=0.0, ge=-1000, le=1000, title="Ground height relative to home (m)")
    sigma_m: float = Field(default=1.0, ge=0, le=1000, title="Error of the ground height (m, 1 sigma)")


class GridGround(_Strict):
    """A height grid (DEM) in the documented ``.npz`` layout of ellipsoidal heights."""

    kind: Literal["grid"] = Field(title="Ground model")
    path: Path = Field(title="Height grid file (.npz: heights, lat0, lon0, dlat, dlon, height_reference)")
    sigma_m: float = Field(default=0.5, ge=0, le=1000, title="Error of the grid's heights (m, 1 sigma)")


Ground = Annotated[EllipsoidGround | HomeGround | GridGround, Field(discriminator="kind")]


class MountAngles(_Strict):
    """Angles of a camera fixed to the platform body (used when a pose carries no gimbal attitude)."""

    yaw_deg: float = Field(default=0.0, ge=-360, le=360, title="Yaw from the platform nose (deg)")
    pitch_deg: float = Field(default=0.0, ge=-90, le=90, title="Pitch, -90 looks straight down (deg)")
    roll_deg: float = Field(default=0.0, ge=-180, le=180, title="Roll (deg)")


class CameraSettings(_Strict):
    """What is known about one camera besides what its frames carry."""

    calibration_file: Path | None = Field(default=None, title="Calibration file (inus-camera-calibration JSON)")
    calibration_zoom: float = Field(default=1.0, ge=1.0, le=200.0, title="Zoom factor the calibration was taken at")
    hfov_deg: float | None = Field(
        default=None, gt=0, lt=180, title="Nominal horizontal field of view at zoom 1 (deg), when not calibrated"
    )
    mount: MountAngles | None = Field(default=None, title="Fixed mounting angles when frames carry no gimbal")
    lever_arm_frd_m: tuple[float, float, float] | None = Field(
        default=None, title="Camera offset from the GNSS antenna in body axes forward, right, down (m)"
    )
    ground: Ground | None = Field(default=None, title="Ground of this camera (default: the service's)")
    errors: ErrorSigmas | None = Field(default=None, title="Pose error sigmas of this camera (default: the service's)")
    jitter: ErrorSigmas | None = Field(
        default=None, title="Frame-to-frame part of this camera's errors, for track filters (default: the service's)"
    )


class AnchorPoint(StrEnum):
    """Which point of a box stands for the object's ground position."""

    CENTROID = "centroid"
    """The box centre (the paper's choice): right for flat objects and straight-down views."""
    BOTTOM = "bottom"
    """The middle of the box's bottom edge: the nearest ground contact of an upright object seen obliquely."""
    CONTACT = "contact"
    """Between the two, from the view angle and the class's height: the centre of the object's footprint."""


class AnchorSettings(_Strict):
    """How one class's boxes become ground points."""

    point: AnchorPoint = Field(title="Box point that stands for the object")
    height_m: float = Field(default=0.0, ge=0, le=100, title="Typical object height (m), for the contact point")
    extent_sigma_m: float = Field(
        default=0.0, ge=0, le=100, title="Horizontal error of that point from the footprint centre (m, 1 sigma)"
    )

    @model_validator(mode="after")
    def _height_for_contact(self) -> AnchorSettings:
        if self.point is AnchorPoint.CONTACT and self.height_m <= 0:
            raise ValueError("the contact point needs the class's height_m")
        return self


def _default_anchors() -> dict[ObjectClass, AnchorSettings]:
    return {
        ObjectClass.PERSON: AnchorSettings(point=AnchorPoint.CONTACT, height_m=1.75, extent_sigma_m=0.15),
        ObjectClass.VEHICLE: AnchorSettings(point=AnchorPoint.CONTACT, height_m=1.8, extent_sigma_m=0.5),
        ObjectClass.VESSEL: AnchorSettings(point=AnchorPoint.CONTACT, height_m=2.5, extent_sigma_m=1.5),
        ObjectClass.UNKNOWN: AnchorSettings(point=AnchorPoint.CENTROID, extent_sigma_m=0.5),
    }


class MotionSettings(_Strict):
    """Speed and heading of tracked objects."""

    accel_psd: float = Field(default=1.0, gt=0, le=100, title="Kalman white-acceleration density (m^2/s^3)")
    idle_s: float = Field(default=30.0, gt=0, le=3600, title="Forget a track not seen for this long (s)")
    max_tracks: int = Field(default=10_000, ge=1, le=1_000_000, title="Most tracks followed at once")
    max_speed_sigma_mps: float = Field(
        default=1.0, gt=0, le=50, title="Publish the speed once its 1-sigma error is below this (m/s)"
    )
    max_heading_sigma_deg: float = Field(
        default=10.0, gt=0, le=180, title="Publish the heading once its 1-sigma error is below this (deg)"
    )
    difference_interval_s: float = Field(default=1.0, gt=0, le=60, title="Interval of the paper's differencing (s)")
    difference_tolerance_s: float = Field(default=0.25, ge=0, le=10, title="Accepted deviation from that interval (s)")


class LocalizationSettings(BaseSettings):
    """What one localization worker does; several workers share the inputs (MQTT v5 shared subscription)."""

    model_config = SettingsConfigDict(
        env_prefix="INUS_LOCALIZATION_", env_nested_delimiter="__", extra="forbid", populate_by_name=True
    )

    instance: str = Field(default="0", pattern=_NAME, title="Instance name (presence topic)")
    staleness_budget_s: float = budget_field(5.0, "detections and track updates")
    share_group: str = Field(default="localization", pattern=_NAME, title="Shared subscription group")
    detections_from: Literal["detections", "tracked"] = Field(
        default="detections",
        title="Localize raw detections, or the tracking service's detections with their track ids (tracked)",
    )
    calibrations_dir: Path | None = Field(
        default=None, title="Folder of calibration files named <calibration id>.json (the frames' calibration)"
    )
    cameras: dict[str, CameraSettings] = Field(default_factory=dict, title="Per-camera settings keyed asset/camera")
    ground: Ground | None = Field(default=None, title="Ground surface of cameras without their own (None: refuse)")
    homes: dict[str, float] = Field(
        default_factory=dict, title="Home (take-off) height above the WGS84 ellipsoid per asset (m)"
    )
    geoid_undulation_m: float | None = Field(
        default=None, ge=-120, le=100, title="Geoid undulation N for poses in MSL (h = H_msl + N, m; None: refuse)"
    )
    errors: ErrorSigmas = Field(default_factory=ErrorSigmas, title="Pose error sigmas of cameras without their own")
    jitter: ErrorSigmas = Field(
        default_factory=lambda: DEFAULT_JITTER,
        title="Frame-to-frame (white) part of the pose errors, for track filters, of cameras without their own",
    )
    anchors: dict[ObjectClass, AnchorSettings] = Field(
        default_factory=_default_anchors, title="Which box point stands for the object, per class"
    )
    motion: MotionSettings = Field(default_factory=MotionSettings, title="Speed and heading of tracks")
    max_range_m: float = Field(default=20_000.0, gt=0, le=200_000, title="Refuse fixes farther than this (m)")

    @field_validator("cameras")
    @classmethod
    def _camera_names(cls, value: dict[str, CameraSettings]) -> dict[str, CameraSettings]:
        bad = [name for name in value if not _CAMERA.match(name)]
        if bad:
            raise ValueError(f"cameras must be keyed asset/camera, got {bad}")
        return value

    @field_validator("anchors")
    @classmethod
    def _every_class(cls, value: dict[ObjectClass, AnchorSettings]) -> dict[ObjectClass, AnchorSettings]:
        return {**_default_anchors(), **value}

    def camera(self, asset: str, camera: str) -> CameraSettings:
        """The settings of ``asset/camera`` (empty when it is not listed)."""
        return self.cameras.get(f"{asset}/{camera}", _EMPTY_CAMERA)

    def errors_for(self, asset: str, camera: str) -> ErrorSigmas:
        """The error sigmas of ``asset/camera``."""
        return self.camera(asset, camera).errors or self.errors

    def jitter_for(self, asset: str, camera: str) -> ErrorSigmas:
        """The frame-to-frame error sigmas of ``asset/camera`` (what a track filter sees as noise)."""
        return self.camera(asset, camera).jitter or self.jitter

    def ground_for(self, asset: str, camera: str) -> Ground | None:
        """The ground model of ``asset/camera``, or None when none is configured."""
        return self.camera(asset, camera).ground or self.ground


_EMPTY_CAMERA = CameraSettings()
