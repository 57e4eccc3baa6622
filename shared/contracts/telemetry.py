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
    platform: Attitude = Field(title="Platform attitude relative to true north and local level")
    gimbal: GimbalAttitude | None = Field(default=None, title="Gimbal attitude")
    camera: CameraState | None = Field(default=None, title="Camera zoom and field of view")
    velocity: VelocityNED | None = Field(default=None, title="Platform velocity")
    home_alt_m: float | None = Field(default=None, title="Home altitude above the ellipsoid (m), when known")
