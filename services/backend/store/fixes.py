"""Localized fixes (LocalizedObject, one per object and frame) and per-frame detections: writes and queries."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from services.backend.store.database import Db
from services.backend.store.documents import message_doc
from services.backend.store.query import Box, Window, at_least, inside, one_of, page, scan
from services.backend.store.writes import Writes
from shared.contracts.detections import Detections
from shared.contracts.localization import LocalizedObject

LOCALIZED = "localized"
DETECTIONS = "detections"


def localized_writes(message: LocalizedObject, now: datetime) -> Writes:
    """A localized object is appended to the ``localized`` channel."""
    return Writes(streamed=[(LOCALIZED, message_doc(message, key=message.capture_time, seq=None, stored_at=now))])


def detections_writes(message: Detections, now: datetime) -> Writes:
    """A frame's detections are appended to the ``detections`` channel (short retention)."""
    return Writes(
        streamed=[(DETECTIONS, message_doc(message, key=message.frame.capture_time, seq=None, stored_at=now))]
    )


def conditions(
    *,
    labels: list[str] | None = None,
    assets: list[str] | None = None,
    cameras: list[str] | None = None,
    sources: list[str] | None = None,
    object_ids: list[str] | None = None,
    min_score: float | None = None,
    box: Box | None = None,
) -> dict[str, Any]:
    """The filter of an event query."""
    return {
        **one_of("label", labels),
        **one_of("asset", assets),
        **one_of("camera", cameras),
        **one_of("source", sources),
        **one_of("object_id", object_ids),
        **at_least("score", min_score),
        **inside(box),
    }


def find_page(db: Db, *, where: dict[str, Any], window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """One page of localized objects and the key to continue after."""
    return page(db[LOCALIZED], where, window, limit)


def find_all(db: Db, *, where: dict[str, Any], window: Window, chunk: int = 1000) -> Any:
    """Every matching localized object, in order (for exports)."""
    return scan(db[LOCALIZED], where, window, chunk)


def get(db: Db, *, event_id: str) -> dict[str, Any] | None:
    """One localized object by id."""
    return db[LOCALIZED].find_one({"_id": str(event_id)})
