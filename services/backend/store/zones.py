"""Zones (GeoJSON polygons with alert rules) and their audit log, streamed live."""

from __future__ import annotations

from typing import Any

from services.backend.store.database import Db

ZONES = "zones"
ZONE_LOG = "zone_log"


def all_zones(db: Db) -> list[dict[str, Any]]:
    """Every zone, oldest first."""
    return list(db[ZONES].find({}).sort("created_key", 1))


def get(db: Db, *, zone_id: str) -> dict[str, Any] | None:
    """One zone."""
    return db[ZONES].find_one({"_id": str(zone_id)})


def insert(db: Db, doc: dict[str, Any]) -> None:
    """Store a new zone."""
    db[ZONES].insert_one(doc)


def replace(db: Db, *, zone_id: str, version: int, doc: dict[str, Any]) -> bool:
    """Replace a zone if it is still at ``version``; whether it was."""
    return db[ZONES].replace_one({"_id": str(zone_id), "version": version}, doc).matched_count == 1


def delete(db: Db, *, zone_id: str) -> bool:
    """Delete a zone; whether it existed."""
    return db[ZONES].delete_one({"_id": str(zone_id)}).deleted_count == 1


def log(db: Db, entry: dict[str, Any]) -> None:
    """Append an audit entry (it carries its stream sequence)."""
    db[ZONE_LOG].insert_one(entry)


def history(db: Db, *, zone_id: str) -> list[dict[str, Any]]:
    """The audit entries of one zone, oldest first."""
    return list(db[ZONE_LOG].find({"zone_id": str(zone_id)}).sort("seq", 1))
