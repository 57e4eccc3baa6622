"""Request and response models of the zones domain."""

from __future__ import annotations

from datetime import datetime
from typing import Literal, Self

from pydantic import Field, model_validator

from services.backend.api.common import StrictModel
from services.backend.lifecycle.geometry import valid_ring
from shared.contracts.common import ObjectClass
from shared.contracts.events import Severity

MAX_POSITIONS = 2000


class Polygon(StrictModel):
    """A GeoJSON Polygon: an outer ring then holes, each closed, of [lon, lat] positions."""

    type: Literal["Polygon"] = Field(title="GeoJSON type")
    coordinates: list[list[list[float]]] = Field(min_length=1, max_length=32, title="Rings of [lon, lat]")

    @model_validator(mode="after")
    def _rings(self) -> Self:
        if sum(len(r) for r in self.coordinates) > MAX_POSITIONS:
            raise ValueError(f"a zone has at most {MAX_POSITIONS} positions")
        for ring in self.coordinates:
            problem = valid_ring(ring)
            if problem:
                raise ValueError(problem)
        return self


class ZoneRules(StrictModel):
    """What a zone alerts on."""

    classes: list[ObjectClass] = Field(default_factory=list, max_length=8, title="Classes watched (empty: all)")
    on_entry: bool = Field(default=True, title="Alert when a watched object enters")
    dwell_s: float | None = Field(default=None, gt=0, le=86_400, title="Alert when one stays longer than (s)")
    max_speed_mps: float | None = Field(default=None, gt=0, le=200, title="Alert when one moves faster than (m/s)")
    severity: Severity = Field(default=Severity.WARNING, title="Severity of its alerts")


class ZoneCreate(ZoneRules):
    """A new zone."""

    name: str = Field(min_length=1, max_length=100, title="Name")
    geometry: Polygon = Field(title="Boundary")


class ZoneUpdate(StrictModel):
    """Changes to a zone (fields left out stay as they are)."""

    name: str | None = Field(default=None, min_length=1, max_length=100, title="Name")
    geometry: Polygon | None = Field(default=None, title="Boundary")
    classes: list[ObjectClass] | None = Field(default=None, max_length=8, title="Classes watched (empty: all)")
    on_entry: bool | None = Field(default=None, title="Alert when a watched object enters")
    dwell_s: float | None = Field(default=None, gt=0, le=86_400, title="Alert when one stays longer than (s)")
    max_speed_mps: float | None = Field(default=None, gt=0, le=200, title="Alert when one moves faster than (m/s)")
    severity: Severity | None = Field(default=None, title="Severity of its alerts")


class Zone(ZoneCreate):
    """A stored zone with who made and last changed it."""

    id: str = Field(title="Zone id")
    version: int = Field(ge=1, title="Incremented by each change")
    created_by: str = Field(title="Officer who created it")
    created_at: datetime = Field(title="When it was created (UTC)")
    updated_by: str = Field(title="Officer who changed it last")
    updated_at: datetime = Field(title="When it was changed last (UTC)")


class ZonePage(StrictModel):
    """Every zone."""

    items: list[Zone] = Field(title="Zones")


class ZoneChange(StrictModel):
    """One entry of a zone's audit trail."""

    zone_id: str = Field(title="Zone id")
    action: Literal["created", "updated", "deleted"] = Field(title="What was done")
    by: str = Field(title="Who did it")
    at: datetime = Field(title="When (UTC)")
    version: int = Field(title="Zone version after the change")


class ZoneHistory(StrictModel):
    """A zone's audit trail, oldest first."""

    items: list[ZoneChange] = Field(title="Changes")
