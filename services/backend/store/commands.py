"""Operator commands (with who and when), their log of acknowledgements and timeouts."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.documents import revive_times
from services.backend.store.keys import sort_key, time_prefix
from services.backend.store.query import Window, one_of, page
from services.backend.store.sequence import allocate
from services.backend.store.writes import Writes
from shared.contracts.base import Message
from shared.contracts.commands import AckStatus, CommandAck

COMMANDS = "commands"
COMMAND_LOG = "command_log"
TIMES = frozenset({"updated_at", "acked_at"})

PENDING = "pending"
TIMEOUT = "timeout"
FINAL = (AckStatus.DONE.value, AckStatus.REJECTED.value, AckStatus.FAILED.value)
_MAY_BECOME: dict[str, list[str]] = {
    AckStatus.ACCEPTED.value: [PENDING, TIMEOUT],
    **{status: [PENDING, TIMEOUT, AckStatus.ACCEPTED.value] for status in FINAL},
}


def _log_entry(ident: str, command_id: str, event: str, status: str, at: datetime, **fields: Any) -> dict[str, Any]:
    return {
        "_id": ident,
        "command_id": command_id,
        "event": event,
        "status": status,
        "time": at,
        "sk": sort_key(at, ident),
        "stored_at": at,
        **fields,
    }


def record_issued(db: Db, *, command: Message, kind: str, deadline: datetime, now: datetime) -> dict[str, Any]:
    """Store a new command (status pending) and log it on the ``commands`` channel."""
    payload = command.model_dump(mode="json")
    doc = {
        "_id": command.id,
        "kind": kind,
        "asset": payload["asset"],
        "camera": payload["camera"],
        "issued_by": payload["issued_by"],
        "issued_at": command.timestamp,
        "payload": payload,
        "status": PENDING,
        "deadline": time_prefix(deadline),
        "deadline_at": deadline,
        "reason": None,
        "handled_by": None,
        "track_id": None,
        "updated_at": now,
        "sk": sort_key(command.timestamp, command.id),
        "stored_at": now,
    }
    db[COMMANDS].insert_one(doc)
    entry = _log_entry(f"{command.id}:issued", command.id, "issued", PENDING, now, kind=kind, asset=doc["asset"])
    entry["camera"] = doc["camera"]
    entry["issued_by"] = doc["issued_by"]
    entry["seq"] = allocate(db, 1)
    db[COMMAND_LOG].insert_one(entry)
    return doc


def mark_failed(db: Db, *, command_id: str, reason: str, now: datetime) -> None:
    """A command that could not be sent at all."""
    db[COMMANDS].update_one(
        {"_id": command_id, "status": PENDING},
        {"$set": {"status": AckStatus.FAILED.value, "reason": reason[:1000], "updated_at": now}},
    )
    entry = _log_entry(f"{command_id}:unsent", command_id, "unsent", AckStatus.FAILED.value, now, reason=reason[:1000])
    entry["seq"] = allocate(db, 1)
    db[COMMAND_LOG].insert_one(entry)


def ack_writes(message: CommandAck, now: datetime) -> Writes:
    """An acknowledgement is logged on the ``commands`` channel and moves the command's status forward."""
    status = message.status.value
    fields = {
        "status": status,
        "handled_by": message.handled_by,
        "reason": message.reason,
        "track_id": message.track_id,
        "acked_at": message.timestamp,
        "updated_at": now,
    }
    op = UpdateOne({"_id": message.command_id, "status": {"$in": _MAY_BECOME[status]}}, {"$set": fields})
    entry = _log_entry(
        message.id,
        message.command_id,
        "ack",
        status,
        message.timestamp,
        kind=message.kind.value,
        asset=message.asset,
        camera=message.camera,
        handled_by=message.handled_by,
        reason=message.reason,
        track_id=message.track_id,
    )
    entry["stored_at"] = now
    return Writes(streamed=[(COMMAND_LOG, entry)], updates=[(COMMANDS, op)])


def expire_overdue(db: Db, *, now: datetime, limit: int = 500) -> list[str]:
    """Mark pending commands past their deadline as timed out (each once, even with several back ends)."""
    overdue = db[COMMANDS].find({"status": PENDING, "deadline": {"$lt": time_prefix(now)}}, {"_id": 1}).limit(limit)
    expired: list[str] = []
    for doc in overdue:
        command_id = str(doc["_id"])
        result = db[COMMANDS].update_one(
            {"_id": command_id, "status": PENDING}, {"$set": {"status": TIMEOUT, "updated_at": now}}
        )
        if result.modified_count:
            entry = _log_entry(f"{command_id}:timeout", command_id, "timeout", TIMEOUT, now)
            entry["seq"] = allocate(db, 1)
            db[COMMAND_LOG].insert_one(entry)
            expired.append(command_id)
    return expired


def conditions(
    *,
    assets: list[str] | None = None,
    cameras: list[str] | None = None,
    kinds: list[str] | None = None,
    statuses: list[str] | None = None,
    issued_by: list[str] | None = None,
) -> dict[str, Any]:
    """The filter of a command query."""
    return {
        **one_of("asset", assets),
        **one_of("camera", cameras),
        **one_of("kind", kinds),
        **one_of("status", statuses),
        **one_of("issued_by", issued_by),
    }


def find_page(db: Db, *, where: dict[str, Any], window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """A page of commands by issue time."""
    docs, after = page(db[COMMANDS], where, window, limit)
    return [revive_times(d, TIMES) or d for d in docs], after


def get(db: Db, *, command_id: str) -> dict[str, Any] | None:
    """One command by id."""
    return revive_times(db[COMMANDS].find_one({"_id": str(command_id)}), TIMES)


def log_of(db: Db, *, command_id: str) -> list[dict[str, Any]]:
    """A command's log (issued, acknowledgements, timeout), oldest first."""
    return list(db[COMMAND_LOG].find({"command_id": str(command_id)}).sort("sk", 1).limit(100))
