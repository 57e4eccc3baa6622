"""The latest status (processed, dropped as stale, lag) of every service instance, one document each."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.documents import revive_times
from services.backend.store.keys import sort_key
from services.backend.store.writes import Writes
from shared.contracts.assets import ServiceStatus

SERVICE_STATUS = "service_status"
TIMES = frozenset({"timestamp", "updated_at"})


def status_writes(message: ServiceStatus, now: datetime) -> Writes:
    """The status becomes its instance's when it is newer than the stored one."""
    name = f"{message.service}/{message.instance}"
    fields = message.model_dump(mode="python", exclude={"schema_version"})
    key = sort_key(message.timestamp, message.id)
    return Writes(
        updates=[
            (SERVICE_STATUS, UpdateOne({"_id": name}, {"$setOnInsert": {"key": ""}}, upsert=True)),
            (
                SERVICE_STATUS,
                UpdateOne({"_id": name, "key": {"$lt": key}}, {"$set": {**fields, "key": key, "updated_at": now}}),
            ),
        ]
    )


def list_statuses(db: Db) -> list[dict[str, Any]]:
    """Every service instance's latest status, by service and instance."""
    docs = (revive_times(d, TIMES) or d for d in db[SERVICE_STATUS].find({}).sort("_id", 1))
    return [d for d in docs if "service" in d]
