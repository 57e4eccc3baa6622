"""Availability of services and status of assets (retained, and sent as last will)."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message, Model, Name


class Availability(StrEnum):
    """Whether a service instance or an asset is reachable."""

    ONLINE = "online"
    OFFLINE = "offline"


class AssetKind(StrEnum):
    """What kind of asset an asset is."""

    UAV = "uav"
    FIXED_CAMERA = "fixed_camera"
    USV = "usv"


class StreamState(StrEnum):
    """State of one video or sensor stream of an asset."""

    OK = "ok"
    STARTING = "starting"
    STALLED = "stalled"
    RETRYING = "retrying"
    FAILED = "failed"


class ServiceAvailability(Message):
    """Retained availability of one service instance; its last will says offline."""

    service: str = Field(min_length=1, max_length=64, title="Service name")
    instance: str = Field(min_length=1, max_length=64, title="Instance name")
    state: Availability = Field(title="Online or offline")
    reason: str | None = Field(default=None, max_length=500, title="Why it went offline, when known")


class CameraInfo(Model):
    """A camera of an asset, as the asset reports it."""

    camera: str = Field(min_length=1, max_length=64, title="Camera name")
    modality: str = Field(default="rgb", pattern="^(rgb|thermal)$", title="rgb or thermal")
    width: int = Field(gt=0, le=16384, title="Image width (px)")
    height: int = Field(gt=0, le=16384, title="Image height (px)")
    stream: StreamState = Field(default=StreamState.STARTING, title="Stream state")
    whep_url: str | None = Field(default=None, max_length=500, title="WHEP endpoint for live video")
    frames_dropped: int = Field(default=0, ge=0, title="Frames dropped by back-pressure so far")
    detail: str | None = Field(default=None, max_length=500, title="Last stream error, if any")


class AssetStatus(Message):
    """Retained status of one asset; its last will says offline."""

    asset: str = Field(min_length=1, max_length=64, title="Asset name")
    kind: AssetKind = Field(title="Asset kind")
    state: Availability = Field(title="Online or offline")
    cameras: list[CameraInfo] = Field(default_factory=list, max_length=32, title="Cameras")
    lidars: list[Name] = Field(default_factory=list, max_length=8, title="LiDAR sensor names")
    last_telemetry: AwareDatetime | None = Field(default=None, title="Time of the newest telemetry sample")
    reason: str | None = Field(default=None, max_length=500, title="Why it went offline, when known")
