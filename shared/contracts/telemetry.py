"""Normalized telemetry: one contract for MAVLink, MISB ST 0601, DJI SRT, JSON and fixed poses."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message
from shared.contracts.common import Attitude, CameraState, GeoPosition, GimbalAttitude, VelocityNED


class TelemetrySource(StrEnum):
    """Which protocol a sample was parsed from."""

    MAVLINK = "mavlink"
    KLV = "klv"
    SRT = "srt"
    JSON = "json"
    FIXED = "fixed"
    SIM = "sim"


class Telemetry(Message):
    """One telemetry sample of an asset, in explicit frames of reference."""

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
    slant_range_m: float | None = Field(default=None, ge=0, title="Distance from the sensor to the frame centre (m)")
