"""Request and response models of the overlays domain."""

from __future__ import annotations

from datetime import datetime
from typing import Literal, Self

from pydantic import AwareDatetime, Field, model_validator

from services.backend.api.common import StrictModel
from services.backend.api.zones.models import Zone
from shared.contracts.common import ObjectClass
from shared.contracts.events import Severity

ExportKind = Literal["objects", "tracks", "zones"]
EXPORT_KINDS: tuple[ExportKind, ...] = ("objects", "tracks", "zones")


class ImportQuery(StrictModel):
    """How an imported file is used; zone rules apply where a feature's own properties give none."""

    target: Literal["zones", "layer"] = Field(title="zones: each polygon becomes a zone; layer: a reference layer")
    name: str | None = Field(default=None, min_length=1, max_length=100, title="Layer name, or zone name prefix")
    classes: list[ObjectClass] | None = Field(default=None, max_length=8, title="Zones: classes watched (none: all)")
    dwell_s: float | None = Field(default=None, gt=0, le=86_400, title="Zones: alert when one stays longer (s)")
    max_speed_mps: float | None = Field(default=None, gt=0, le=200, title="Zones: alert when one moves faster (m/s)")
    severity: Severity | None = Field(default=None, title="Zones: severity of their alerts (default warning)")


class Skipped(StrictModel):
    """A feature of the file that was not used, and why."""

    feature: int = Field(title="Its index in the file (0 first)")
    name: str = Field(title="Its name")
    error: str = Field(title="Why it was left out")


class ReferenceLayer(StrictModel):
    """An imported reference layer (its features come from GET /overlays/{id})."""

    id: str = Field(title="Layer id")
    name: str = Field(title="Name")
    source_format: Literal["kml", "kmz", "geojson"] = Field(title="Format of the imported file")
    feature_count: int = Field(ge=0, title="Features")
    bounds: tuple[float, float, float, float] = Field(title="west, south, east, north (deg)")
    created_by: str = Field(title="Officer who imported it")
    created_at: datetime = Field(title="When (UTC)")


class ImportResult(StrictModel):
    """What an import made."""

    target: Literal["zones", "layer"] = Field(title="What the features became")
    zones: list[Zone] = Field(title="Zones created (target zones)")
    layer: ReferenceLayer | None = Field(title="Reference layer created (target layer)")
    skipped: list[Skipped] = Field(title="Features left out")


class ReferenceLayerPage(StrictModel):
    """Every reference layer."""

    items: list[ReferenceLayer] = Field(title="Reference layers")


class ExportQuery(StrictModel):
    """What to export: objects and tracks seen in a time window, and the zones."""

    format: Literal["kml", "geojson"] = Field(default="kml", title="KML 2.2 or GeoJSON (RFC 7946)")
    start: AwareDatetime | None = Field(default=None, title="Objects and tracks last seen from (inclusive)")
    end: AwareDatetime | None = Field(default=None, title="Objects and tracks last seen until (exclusive)")
    include: list[ExportKind] = Field(
        default_factory=lambda: list(EXPORT_KINDS), title="Which of objects, tracks, zones"
    )

    @model_validator(mode="after")
    def _window(self) -> Self:
        if self.start is not None and self.end is not None and self.end <= self.start:
            raise ValueError("end must be after start")
        if not self.include:
            raise ValueError("include at least one of objects, tracks, zones")
        return self
