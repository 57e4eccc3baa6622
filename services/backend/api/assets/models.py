"""Request and response models of the assets domain."""

from __future__ import annotations

from typing import Literal

from pydantic import AwareDatetime, Field

from services.backend.api.common import ListQuery, Name, StrictModel
from shared.contracts.assets import AssetKind, Availability, CameraInfo
from shared.contracts.telemetry import Telemetry


class AssetItem(StrictModel):
    """An asset as last reported: status (from its retained status) and pose (newest telemetry)."""

    asset: str = Field(title="Asset name")
    kind: AssetKind | None = Field(default=None, title="Asset kind (None until a status arrived)")
    state: Availability | None = Field(default=None, title="online or offline (None until a status arrived)")
    cameras: list[CameraInfo] = Field(default_factory=list, title="Cameras and their streams")
    lidars: list[str] = Field(default_factory=list, title="LiDAR sensors")
    reason: str | None = Field(default=None, title="Why it went offline, when known")
    status_time: AwareDatetime | None = Field(default=None, title="Time of the status")
    telemetry: Telemetry | None = Field(default=None, title="Newest telemetry sample")
    updated_at: AwareDatetime | None = Field(default=None, title="When the back end last changed this record")


class AssetList(StrictModel):
    """Every known asset."""

    items: list[AssetItem] = Field(title="Assets by name")


class AssetQuery(StrictModel):
    """Filters of the asset list."""

    asset: list[Name] | None = Field(default=None, title="Only these assets")
    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class AssetFormatQuery(StrictModel):
    """Output format of one asset."""

    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class TelemetryQuery(ListQuery):
    """Time range and paging of an asset's telemetry track."""

    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class TelemetryPage(StrictModel):
    """A page of an asset's downsampled telemetry track."""

    items: list[Telemetry] = Field(title="Telemetry samples")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")


class ServiceItem(StrictModel):
    """The latest availability of one service instance."""

    service: str = Field(title="Service name")
    instance: str = Field(title="Instance name")
    state: Availability = Field(title="online or offline")
    reason: str | None = Field(default=None, title="Why it went offline, when known")
    timestamp: AwareDatetime = Field(title="Time of the availability message")


class ServiceList(StrictModel):
    """Every service instance seen."""

    items: list[ServiceItem] = Field(title="Service instances")


class ServiceStatusItem(StrictModel):
    """The latest counters of one service instance."""

    service: str = Field(title="Service name")
    instance: str = Field(title="Instance name")
    processed: int = Field(title="Messages handled within the staleness budget since the instance started")
    dropped_stale: int = Field(title="Messages dropped since start, captured longer ago than the budget")
    lag_s: float | None = Field(default=None, title="Capture-to-handling lag of the last message handled (s)")
    budget_s: float = Field(title="The instance's staleness budget (s)")
    current: bool = Field(title="Whether the status is recent (within three of its intervals)")
    timestamp: AwareDatetime = Field(title="Time of the status message")


class ServiceStatusList(StrictModel):
    """Every service instance's counters, and their sums for a status bar."""

    items: list[ServiceStatusItem] = Field(title="Service instances")
    dropped_stale: int = Field(title="Messages dropped as stale, summed over the instances")
    lag_s: float | None = Field(title="Largest lag of the current instances (s); null when none is current")
