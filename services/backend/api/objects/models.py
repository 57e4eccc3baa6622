"""Request and response models of the object-events domain."""

from __future__ import annotations

from pydantic import Field

from services.backend.api.common import ListQuery, Name, StrictModel
from shared.contracts.common import ObjectClass
from shared.contracts.events import EventPhase, ObjectEvent


class ObjectQuery(ListQuery):
    """Filters of the object-event list (by last-seen time)."""

    label: list[ObjectClass] | None = Field(default=None, title="Classes")
    asset: list[Name] | None = Field(default=None, title="Assets")
    camera: list[Name] | None = Field(default=None, title="Cameras")
    phase: list[EventPhase] | None = Field(default=None, title="new, update (running) or end")
    min_score: float | None = Field(default=None, ge=0, le=1, title="Lowest best score")


class ObjectPage(StrictModel):
    """A page of object events."""

    items: list[ObjectEvent] = Field(title="Object events")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")
