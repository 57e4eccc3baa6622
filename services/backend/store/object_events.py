"""Object events (one document per tracked object, rewritten as it changes): writes and queries."""

from __future__ import annotations

import json
from collections.abc import Iterator
from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.keys import sort_key, time_prefix
from services.backend.store.query import Window, at_least, one_of, page
from services.backend.store.writes import Writes
from shared.contracts.events import ObjectEvent

OBJECT_EVENTS = "object_events"
OBJECT_LOG = "object_log"
_STORAGE = frozenset({"_id", "lk", "sk", "seq", "stored_at", "state"})
RUNNING = ("new", "update")


def event_writes(message: ObjectEvent, now: datetime, state: dict[str, Any] | None = None) -> Writes:
    """The event's newest state replaces its document (JSON types only: both servers read them back alike),
    and the change (new, update or end) is appended to the ``object_log`` live-stream channel.

    ``state`` (a durable lifecycle's whole state of a running event) is kept in the document's ``state``
    field, for the instance that takes the object over; an ended event drops it. It is stored as JSON text:
    nx-27017 keeps 15 significant digits of a number, and the next holder must go on from the same floats
    (a speed computed from rounded positions differs in its last digits).
    """
    doc = message.model_dump(mode="json")
    entry = {**doc, "_id": message.id, "sk": sort_key(message.last_seen, message.id), "stored_at": now.isoformat()}
    doc["lk"] = sort_key(message.last_seen, message.event_id)
    doc["stored_at"] = now.isoformat()
    update: dict[str, Any] = {"$set": doc}
    if state is not None:
        doc["state"] = json.dumps(state, separators=(",", ":"))
    elif message.phase.value not in RUNNING:
        update["$unset"] = {"state": ""}
    return Writes(
        updates=[(OBJECT_EVENTS, UpdateOne({"_id": message.event_id}, update, upsert=True))],
        streamed=[(OBJECT_LOG, entry)],
    )


def running_states(db: Db) -> Iterator[tuple[str, dict[str, Any]]]:
    """The stored whole state of every running event (durable lifecycle), with its asset."""
    where = {"phase": {"$in": list(RUNNING)}, "state": {"$exists": True}}
    for doc in db[OBJECT_EVENTS].find(where, {"asset": 1, "state": 1}):
        yield str(doc["asset"]), json.loads(doc["state"])


def to_event(doc: dict[str, Any]) -> ObjectEvent:
    """A stored document as the contract model."""
    return ObjectEvent.model_validate({k: v for k, v in doc.items() if k not in _STORAGE})


def conditions(
    *,
    labels: list[str] | None = None,
    assets: list[str] | None = None,
    cameras: list[str] | None = None,
    phases: list[str] | None = None,
    min_score: float | None = None,
) -> dict[str, Any]:
    """The filter of an object-event query."""
    return {
        **one_of("label", labels),
        **one_of("asset", assets),
        **one_of("camera", cameras),
        **one_of("phase", phases),
        **at_least("best_score", min_score),
    }


def find_page(db: Db, *, where: dict[str, Any], window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """One page of object events by last-seen time and the key to continue after."""
    return page(db[OBJECT_EVENTS], where, window, limit, field="lk")


def get(db: Db, *, event_id: str) -> dict[str, Any] | None:
    """One object event by its event id."""
    return db[OBJECT_EVENTS].find_one({"_id": str(event_id)})


def newest_of_track(db: Db, *, object_id: str) -> dict[str, Any] | None:
    """The most recently seen event of a track id."""
    found = list(db[OBJECT_EVENTS].find({"object_id": str(object_id)}).sort("lk", -1).limit(1))
    return found[0] if found else None


def seen_by(db: Db, *, asset: str, camera: str, start: datetime, end: datetime, limit: int = 5000) -> list[ObjectEvent]:
    """The events of a camera's objects seen in ``[start, end)`` (last seen from ``start`` on, first before ``end``)."""
    where = {"asset": asset, "camera": camera, "lk": {"$gte": time_prefix(start)}}
    docs = db[OBJECT_EVENTS].find(where).sort("lk", 1).limit(limit)
    events = [to_event(doc) for doc in docs]
    return [e for e in events if e.first_seen < end]
