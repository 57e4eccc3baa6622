"""Assets (latest status and pose), their status log, downsampled telemetry, and service availability."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.documents import message_doc, revive_times
from services.backend.store.downsample import Downsampler
from services.backend.store.keys import bucket, sort_key
from services.backend.store.query import Window, page
from services.backend.store.writes import Writes
from shared.contracts.assets import AssetStatus, Availability, ServiceAvailability
from shared.contracts.telemetry import Telemetry

ASSETS = "assets"
ASSET_STATUS = "asset_status"
ASSET_LIFECYCLE = "asset_lifecycle"
TELEMETRY = "telemetry"
SERVICES = "services"
ASSET_TIMES = frozenset({"status_time", "last_telemetry", "updated_at"})
SERVICE_TIMES = frozenset({"timestamp", "updated_at"})


def _latest(name: str, key_field: str, key: str, fields: dict[str, Any], now: datetime) -> list[UpdateOne]:
    """Create the document if needed, then set ``fields`` only if ``key`` is newer than what is stored."""
    return [
        UpdateOne({"_id": name}, {"$setOnInsert": {"asset": name, "status_key": "", "telemetry_key": ""}}, upsert=True),
        UpdateOne({"_id": name, key_field: {"$lt": key}}, {"$set": {**fields, key_field: key, "updated_at": now}}),
    ]


def presence_time(stamped: datetime, state: Availability, now: datetime) -> datetime:
    """When a presence message took effect, for ordering.

    An offline last will is built when its connection opens, so its own timestamp is older than every
    online status sent over that connection; it takes effect when the broker delivers it.
    """
    return max(stamped, now) if state is Availability.OFFLINE else stamped


def status_writes(message: AssetStatus, now: datetime) -> Writes:
    """A status is logged on the ``assets`` channel and becomes the asset's state when it is the newest."""
    status = message.model_dump(mode="python", exclude={"id", "schema_version", "asset"})
    status["status_time"] = status.pop("timestamp")
    status["status_id"] = message.id
    effective = presence_time(message.timestamp, message.state, now)
    ops = _latest(message.asset, "status_key", sort_key(effective, message.id), status, now)
    doc = message_doc(message, key=message.timestamp, seq=None, stored_at=now)
    return Writes(streamed=[(ASSET_STATUS, doc)], updates=[(ASSETS, op) for op in ops])


def telemetry_writes(message: Telemetry, now: datetime, sampler: Downsampler, interval_s: float) -> Writes:
    """The newest sample becomes the asset's pose; one sample per interval goes to the telemetry track."""
    sample = message.model_dump(mode="python")
    ops = _latest(message.asset, "telemetry_key", sort_key(message.sample_time, message.id), {"telemetry": sample}, now)
    writes = Writes(updates=[(ASSETS, op) for op in ops])
    slot = bucket(message.sample_time, interval_s)
    if sampler.admit(message.asset, slot):
        doc = message_doc(message, key=message.sample_time, seq=None, stored_at=now)
        doc["message_id"] = doc.pop("_id")
        doc["_id"] = f"{message.asset}:{slot}"
        writes.streamed.append((TELEMETRY, doc))
    return writes


def service_writes(message: ServiceAvailability, now: datetime) -> Writes:
    """The newest availability of a service instance."""
    name = f"{message.service}/{message.instance}"
    fields = message.model_dump(mode="python", exclude={"schema_version"})
    key = sort_key(presence_time(message.timestamp, message.state, now), message.id)
    return Writes(
        updates=[
            (SERVICES, UpdateOne({"_id": name}, {"$setOnInsert": {"key": ""}}, upsert=True)),
            (
                SERVICES,
                UpdateOne({"_id": name, "key": {"$lt": key}}, {"$set": {**fields, "key": key, "updated_at": now}}),
            ),
        ]
    )


def list_assets(db: Db, *, names: list[str] | None = None) -> list[dict[str, Any]]:
    """Every asset (or the named ones), by name."""
    query: dict[str, Any] = {"_id": {"$in": [str(n) for n in names]}} if names else {}
    return [revive_times(d, ASSET_TIMES) or d for d in db[ASSETS].find(query).sort("_id", 1)]


def get_asset(db: Db, *, name: str) -> dict[str, Any] | None:
    """One asset by name."""
    return revive_times(db[ASSETS].find_one({"_id": str(name)}), ASSET_TIMES)


def telemetry_page(db: Db, *, asset: str, window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """A page of an asset's downsampled telemetry track."""
    return page(db[TELEMETRY], {"asset": str(asset)}, window, limit)


def list_services(db: Db) -> list[dict[str, Any]]:
    """Every service instance's latest availability."""
    return [revive_times(d, SERVICE_TIMES) or d for d in db[SERVICES].find({}).sort("_id", 1)]


def lifecycle_state_writes(asset: str, state: dict[str, Any]) -> Writes:
    """The availability and stream states the lifecycle's alerts compare an asset's next status with, in the
    order it received statuses (a partitioned lifecycle's next holder goes on from them)."""
    return Writes(updates=[(ASSET_LIFECYCLE, UpdateOne({"_id": asset}, {"$set": state}, upsert=True))])


def lifecycle_states(db: Db) -> dict[str, dict[str, Any]]:
    """Every asset's states as :func:`lifecycle_state_writes` stored them, by asset."""
    return {str(d["_id"]): {k: v for k, v in d.items() if k != "_id"} for d in db[ASSET_LIFECYCLE].find({})}
