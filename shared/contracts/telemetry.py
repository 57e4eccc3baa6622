"""Normalized telemetry: one contract for MAVLink, MISB ST 0601, DJI SRT, JSON and fixed poses."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message
from shared.contracts.common import (
    Attitude,
    CameraState,
    GeoPoint,
    GeoPosition,
    GimbalAttitude,
    Pose,
    VelocityNED,
)


class TelemetrySource(StrEnum):
    """Which protocol a sample was parsed from."""

    MAVLINK = "mavlink"
    DATAFLASH = "dataflash"
    ULOG = "ulog"
    KLV = "klv"
    SRT = "srt"
    JSON = "json"
    FIXED = "fixed"
    SIM = "sim"


class Telemetry(Message):
    """One telemetry sample of an asset, in explicit frames of reference.

    ``frame_center``, ``frame_corners``, ``slant_range_m`` and ``target_width_m`` are where the sensor itself
    says it looks (MISB ST 0601 tags 23-25, 26-33 / 82-89, 21, 22), computed on board; the platform's own
    georeferencing of the same image is done from the pose and may be compared with them.
    """

    asset: str = Field(min_length=1, max_length=64, title="Asset name")
    sample_time: AwareDatetime = Field(title="When the sample was measured (UTC)")
    source: TelemetrySource = Field(title="Protocol the sample came from")
    position: GeoPosition = Field(title="Platform position")
    platform: Attitude | None = Field(
        default=None, title="Platform attitude relative to true north and local level (None: not reported)"
    )
    gimbal: GimbalAttitude | None = Field(default=None, title="Gimbal attitude")
    camera: CameraState | None = Field(default=None, title="Camera zoom and field of view")
    velocity: VelocityNED | None = Field(default=None, title="Platform velocity")
    home_alt_m: float | None = Field(default=None, title="Home altitude above the ellipsoid (m), when known")
    frame_center: GeoPosition | None = Field(default=None, title="Ground point at the image centre, when reported")
    frame_corners: list[GeoPoint] | None = Field(
        default=None,
        min_length=4,
        max_length=4,
        title="Ground points of the image corners, when reported: upper left, upper right, lower right, lower left",
    )
    slant_range_m: float | None = Field(default=None, ge=0, title="Distance from the sensor to the frame centre (m)")
    target_width_m: float | None = Field(
        default=None, ge=0, title="Width of the ground the image covers at the frame centre (m), when reported"
    )

    def pose(self) -> Pose:
        """Where the sensor is and where it looks, as this sample reports it."""
        return Pose(
            position=self.position,
            platform=self.platform,
            gimbal=self.gimbal,
            camera=self.camera,
            velocity=self.velocity,
        )
