"""Alerts: one document per alert (its state) and a streamed log of its changes (raised, acknowledged)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.keys import sort_key
from services.backend.store.query import Window, one_of, page
from services.backend.store.writes import Writes
from shared.contracts.events import Alert

ALERTS = "alerts"
ALERT_LOG = "alert_log"
_STORAGE = frozenset({"_id", "sk", "seq", "stored_at", "alert_id", "change", "open"})


def _doc(alert: Alert) -> dict[str, Any]:
    doc = alert.model_dump(mode="json", exclude={"id"})
    doc["sk"] = sort_key(alert.raised_at, alert.id)
    return doc


def raised_writes(alert: Alert, now: datetime) -> Writes:
    """A new alert: its state document and a ``raised`` entry on the live stream (both keyed: idempotent).

    The state document is an update (created only if absent), so it is written before the object events of its
    batch: an instance that dies between the two leaves the alert stored rather than the stay marked alerted
    without it (the next holder of the object does not raise it again)."""
    state = {**_doc(alert), "open": "yes", "stored_at": now.isoformat()}
    entry = {**_doc(alert), "_id": f"{alert.id}-raised", "alert_id": alert.id, "change": "raised"}
    create = UpdateOne({"_id": alert.id}, {"$setOnInsert": state}, upsert=True)
    return Writes(updates=[(ALERTS, create)], streamed=[(ALERT_LOG, entry)])


def to_alert(doc: dict[str, Any]) -> Alert:
    """A stored document (state or log entry) as the contract model."""
    ident = doc.get("alert_id") or doc["_id"]
    return Alert.model_validate({**{k: v for k, v in doc.items() if k not in _STORAGE}, "id": ident})


def acknowledge(db: Db, *, alert_id: str, user: str, now: datetime) -> dict[str, Any] | None:
    """Mark an open alert acknowledged by ``user``; None when there is no open alert of that id."""
    change = {"acknowledged_by": user, "acknowledged_at": now.isoformat(), "open": "no"}
    result = db[ALERTS].update_one({"_id": str(alert_id), "open": "yes"}, {"$set": change})
    if result.matched_count == 0:
        return None
    return db[ALERTS].find_one({"_id": str(alert_id)})


def ack_entry(doc: dict[str, Any], seq: int) -> dict[str, Any]:
    """The live-stream entry of an acknowledgement (a snapshot of the acknowledged alert)."""
    fields = {k: v for k, v in doc.items() if k not in _STORAGE}
    return {**fields, "sk": doc["sk"], "_id": f"{doc['_id']}-ack", "alert_id": doc["_id"], "change": "ack", "seq": seq}


def conditions(*, kinds: list[str] | None, severities: list[str] | None, open_only: bool | None) -> dict[str, Any]:
    """The filter of an alert query."""
    where = {**one_of("kind", kinds), **one_of("severity", severities)}
    if open_only is not None:
        where["open"] = "yes" if open_only else "no"
    return where


def find_page(db: Db, *, where: dict[str, Any], window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """One page of alerts by raise time."""
    return page(db[ALERTS], where, window, limit)


def get(db: Db, *, alert_id: str) -> dict[str, Any] | None:
    """One alert by id."""
    return db[ALERTS].find_one({"_id": str(alert_id)})
