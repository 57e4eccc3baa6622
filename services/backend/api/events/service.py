"""Event queries: plain functions over the store."""

from __future__ import annotations

from collections.abc import Iterator
from itertools import islice
from typing import Any

from services.backend.api.events.models import EventQuery
from services.backend.http import formats
from services.backend.store import fixes
from services.backend.store.database import Db
from services.backend.store.documents import to_model
from services.backend.store.query import Window
from shared.contracts.localization import LocalizedObject

CSV_COLUMNS = (
    "id",
    "capture_time",
    "label",
    "score",
    "source",
    "object_id",
    "asset",
    "camera",
    "frame_seq",
    "position.lat",
    "position.lon",
    "position.alt_m",
    "position.alt_ref",
    "utm.zone",
    "utm.hemisphere",
    "utm.easting",
    "utm.northing",
    "utm.epsg",
    "uncertainty.ce90_m",
    "uncertainty.le90_m",
    "uncertainty.ellipse_major_m",
    "uncertainty.ellipse_minor_m",
    "uncertainty.ellipse_azimuth_deg",
    "speed_mps",
    "heading_deg",
    "box.x1",
    "box.y1",
    "box.x2",
    "box.y2",
    "timestamp",
)


def _where(query: EventQuery) -> dict[str, Any]:
    return fixes.conditions(
        labels=[v.value for v in query.label or []],
        assets=query.asset,
        cameras=query.camera,
        sources=[v.value for v in query.source or []],
        object_ids=query.object_id,
        min_score=query.min_score,
        box=query.box(),
    )


def list_events(*, db: Db, query: EventQuery, window: Window) -> tuple[list[LocalizedObject], str | None]:
    """A page of events and the sort key to continue after."""
    docs, after = fixes.find_page(db, where=_where(query), window=window, limit=query.limit)
    return [to_model(LocalizedObject, d) for d in docs], after


def export_rows(*, db: Db, query: EventQuery, window: Window, max_rows: int) -> Iterator[dict[str, Any]]:
    """Every matching event (up to ``max_rows``) as a flat CSV row."""
    for doc in islice(fixes.find_all(db, where=_where(query), window=window), max_rows):
        yield formats.flatten(to_model(LocalizedObject, doc).model_dump(mode="json"))


def get_event(*, db: Db, event_id: str) -> LocalizedObject | None:
    """One event by id."""
    doc = fixes.get(db, event_id=event_id)
    return None if doc is None else to_model(LocalizedObject, doc)


def feature(event: LocalizedObject) -> dict[str, Any]:
    """An event as a GeoJSON Feature (a Point; the other fields as properties)."""
    props = event.model_dump(mode="json", exclude={"position"})
    props["alt_m"] = event.position.alt_m
    return formats.feature(event.id, formats.point(event.position.lon, event.position.lat, event.position.alt_m), props)
