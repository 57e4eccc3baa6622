"""Event snapshots as binary documents (one per event, replaced by a better-scored crop)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from bson.binary import Binary
from pymongo import UpdateOne

from services.backend.lifecycle.snapshots import Snapshot
from services.backend.store.database import Db
from services.backend.store.keys import sort_key
from services.backend.store.writes import Writes, update_in_order

SNAPSHOTS = "snapshots"


def snapshot_writes(shots: list[Snapshot], now: datetime) -> Writes:
    """Upserts that keep, per event, the crop of the best score (a worse one loses on the score filter)."""
    ops = []
    for s in shots:
        doc = {
            "jpeg": Binary(s.jpeg),
            "object_id": s.object_id,
            "frame_seq": s.frame_seq,
            "score": s.score,
            "capture_time": s.capture_time.isoformat(),
            "width": s.width,
            "height": s.height,
            "sk": sort_key(s.capture_time, s.event_id),
            "stored_at": now.isoformat(),
        }
        ops.append((SNAPSHOTS, UpdateOne({"_id": s.event_id, "score": {"$lt": s.score}}, {"$set": doc}, upsert=True)))
    return Writes(updates=ops)


def store(db: Db, shots: list[Snapshot], now: datetime) -> None:
    """Write snapshots now (for those completed when their frame arrived)."""
    writes = snapshot_writes(shots, now)
    if writes.updates:
        update_in_order(db, SNAPSHOTS, [op for _, op in writes.updates])


def get(db: Db, *, event_id: str) -> dict[str, Any] | None:
    """The snapshot of an event."""
    return db[SNAPSHOTS].find_one({"_id": str(event_id)})
