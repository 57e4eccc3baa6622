"""Availability of services and status of assets (retained, and sent as last will)."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message, Model, Name
from shared.contracts.recordings import RecordingState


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


class ServiceStatus(Message):
    """Periodic counters of one service instance: what its stages handled, dropped as stale, and how late."""

    service: str = Field(min_length=1, max_length=64, title="Service name")
    instance: str = Field(min_length=1, max_length=64, title="Instance name")
    processed: int = Field(ge=0, title="Messages handled within the staleness budget since start")
    dropped_stale: int = Field(ge=0, title="Messages dropped since start, captured longer ago than the budget")
    lag_s: float | None = Field(
        default=None, ge=0, le=1e7, title="Capture-to-handling lag of the last message handled (s); null before one"
    )
    budget_s: float = Field(gt=0, le=3600, title="The staleness budget of the service (s)")
    interval_s: float = Field(gt=0, le=3600, title="Seconds until the next status")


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
    recording: RecordingState | None = Field(default=None, title="What its recorder does (None: not recorded)")
    recording_detail: str | None = Field(default=None, max_length=500, title="Why it is not recording, if it is not")


class AssetStatus(Message):
    """Retained status of one asset; its last will says offline."""

    asset: str = Field(min_length=1, max_length=64, title="Asset name")
    kind: AssetKind = Field(title="Asset kind")
    state: Availability = Field(title="Online or offline")
    cameras: list[CameraInfo] = Field(default_factory=list, max_length=32, title="Cameras")
    lidars: list[Name] = Field(default_factory=list, max_length=8, title="LiDAR sensor names")
    last_telemetry: AwareDatetime | None = Field(default=None, title="Time of the newest telemetry sample")
    reason: str | None = Field(default=None, max_length=500, title="Why it went offline, when known")
