"""Reference layers: imported overlays kept as GeoJSON features, shown on the map, never alerting."""

from __future__ import annotations

from typing import Any

from services.backend.store.database import Db

OVERLAYS = "overlays"
_SUMMARY = {"features": 0}


def insert(db: Db, doc: dict[str, Any]) -> None:
    """Store a new reference layer."""
    db[OVERLAYS].insert_one(doc)


def summaries(db: Db) -> list[dict[str, Any]]:
    """Every reference layer without its features, oldest first."""
    return list(db[OVERLAYS].find({}, _SUMMARY).sort("created_key", 1))


def get(db: Db, *, overlay_id: str) -> dict[str, Any] | None:
    """One reference layer with its features."""
    return db[OVERLAYS].find_one({"_id": str(overlay_id)})


def delete(db: Db, *, overlay_id: str) -> bool:
    """Delete a reference layer; whether it existed."""
    return db[OVERLAYS].delete_one({"_id": str(overlay_id)}).deleted_count == 1
