"""Request and response models of the events domain."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from services.backend.api.common import BoxQuery, Ident, ListQuery, Name, StrictModel
from shared.contracts.common import ObjectClass
from shared.contracts.localization import FixSource, LocalizedObject


class EventQuery(ListQuery, BoxQuery):
    """Filters of the event list (repeat a parameter or separate values by commas for several)."""

    label: list[ObjectClass] | None = Field(default=None, title="Object classes")
    asset: list[Name] | None = Field(default=None, title="Assets that saw it")
    camera: list[Name] | None = Field(default=None, title="Cameras that saw it")
    source: list[FixSource] | None = Field(default=None, title="detection or track")
    object_id: list[Ident] | None = Field(default=None, title="Track or detection ids")
    min_score: float | None = Field(default=None, ge=0, le=1, title="Lowest score")
    format: Literal["json", "geojson", "csv"] | None = Field(
        default=None, title="Output format (default: from the Accept header, else json)"
    )


class EventFormatQuery(StrictModel):
    """Output format of one event."""

    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class EventPage(StrictModel):
    """A page of events, newest first unless sorted otherwise."""

    items: list[LocalizedObject] = Field(title="Events")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")
