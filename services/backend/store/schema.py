"""Every collection, the indexes its queries need, and retention: deleting what is older than configured."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from pymongo.database import Database

from services.backend.store.keys import time_prefix

logger = logging.getLogger(__name__)

Index = tuple[tuple[str, int], ...]
ASC = 1


@dataclass(frozen=True, slots=True)
class CollectionSpec:
    """A collection, the indexes of its queries and the time-prefixed key its retention counts from."""

    name: str
    indexes: tuple[Index, ...] = ()
    retention_key: str | None = "sk"


def _ix(*fields: str) -> Index:
    return tuple((f, ASC) for f in fields)


# nx-27017 refuses compound indexes that contain ``_id``, executes range filters on dates slowly, and slows
# every query of a collection that has a TTL index; so every query filters and sorts on a string key that
# starts with the zero-padded epoch milliseconds (``sk``, ``lk``), and retention deletes on that key.
SPECS: tuple[CollectionSpec, ...] = (
    CollectionSpec("localized", (_ix("sk"), _ix("seq"), _ix("label", "sk"), _ix("asset", "sk"))),
    CollectionSpec("detections", (_ix("sk"), _ix("seq"))),
    CollectionSpec("telemetry", (_ix("sk"), _ix("asset", "sk"), _ix("seq"))),
    CollectionSpec("asset_status", (_ix("sk"), _ix("seq"))),
    CollectionSpec("assets", (), retention_key=None),
    CollectionSpec("services", (), retention_key=None),
    CollectionSpec("track_updates", (_ix("sk"), _ix("seq"), _ix("track_id", "sk"))),
    CollectionSpec("tracks", (_ix("lk"),), retention_key="lk"),
    CollectionSpec("track_points", (_ix("sk"), _ix("track_id", "sk"))),
    CollectionSpec("obstacles", (_ix("sk"), _ix("seq"), _ix("group", "sk"))),
    CollectionSpec("commands", (_ix("sk"), _ix("status", "deadline"))),
    CollectionSpec("command_log", (_ix("sk"), _ix("seq"), _ix("command_id", "sk"))),
    CollectionSpec("dead_letters", (_ix("sk"),)),
    CollectionSpec("users", (), retention_key=None),
    CollectionSpec("tokens", (_ix("token_id"), _ix("user"), _ix("expires_key")), retention_key=None),
    CollectionSpec("counters", (), retention_key=None),
    CollectionSpec("lifecycle_leases", (), retention_key=None),
    CollectionSpec("asset_lifecycle", (), retention_key=None),
    CollectionSpec(
        "object_events",
        (_ix("lk"), _ix("label", "lk"), _ix("asset", "lk"), _ix("object_id", "lk"), _ix("phase")),
        retention_key="lk",
    ),
    CollectionSpec("object_log", (_ix("sk"), _ix("seq"))),
    CollectionSpec("snapshots", (_ix("sk"),)),
    CollectionSpec("alerts", (_ix("sk"), _ix("open", "sk"))),
    CollectionSpec("alert_log", (_ix("sk"), _ix("seq"))),
    CollectionSpec("zones", (_ix("created_key"),), retention_key=None),
    CollectionSpec("zone_log", (_ix("seq"), _ix("zone_id", "seq")), retention_key=None),
    CollectionSpec("overlays", (_ix("created_key"),), retention_key=None),
    CollectionSpec("recordings", (_ix("cam", "sk"),), retention_key=None),  # rows leave when ingest removes files
    CollectionSpec("clip_log", (_ix("sk"),)),
)


def ensure_schema(db: Database[dict[str, Any]]) -> None:
    """Create every index the queries need (creating an existing index changes nothing)."""
    for spec in SPECS:
        for index in spec.indexes:
            db[spec.name].create_index(list(index))


def purge(db: Database[dict[str, Any]], retention_s: Mapping[str, int], now: datetime) -> dict[str, int]:
    """Delete what is older than each collection's retention, and expired tokens; returns counts deleted."""
    deleted: dict[str, int] = {}
    for spec in SPECS:
        keep = retention_s.get(spec.name, 0)
        if spec.retention_key is None or not keep:
            continue
        cutoff = time_prefix(now - timedelta(seconds=keep))
        deleted[spec.name] = db[spec.name].delete_many({spec.retention_key: {"$lt": cutoff}}).deleted_count
    deleted["tokens"] = db["tokens"].delete_many({"expires_key": {"$lt": time_prefix(now)}}).deleted_count
    return deleted
