"""The index of recorded segments (one document per segment, by camera and time) and the clip audit trail.

Ingest owns the files; the back end keeps where each one is (``url``) and its times, so a time range of a
camera is found without asking ingest. A segment's first announcement is stored as it is (announcing it again
after an ingest restart changes nothing); its removal by retention marks it ``removed`` and it leaves the index.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.keys import sort_key, time_prefix
from services.backend.store.writes import Writes
from shared.contracts.recordings import RecordingSegment, SegmentChange

RECORDINGS = "recordings"
CLIP_LOG = "clip_log"
MAX_SEGMENTS = 2000
"""Most segments one query returns (about 5.5 hours of 10 s segments)."""


def camera_key(asset: str, camera: str) -> str:
    """The index's camera key."""
    return f"{asset}/{camera}"


def segment_writes(message: RecordingSegment, now: datetime) -> Writes:
    """A closed segment is inserted once; a removed one is marked so."""
    key = {"_id": message.path}
    if message.change is SegmentChange.REMOVED:
        update = {"$set": {"state": SegmentChange.REMOVED.value, "removed_at": now}}
        return Writes(updates=[(RECORDINGS, UpdateOne(key, update))])
    doc = {
        "cam": camera_key(message.asset, message.camera),
        "asset": message.asset,
        "camera": message.camera,
        "start": message.start,
        "end": message.end,
        "sk": sort_key(message.start, message.path),
        "ek": sort_key(message.end, message.path),
        "frames": message.frames,
        "klv_units": message.klv_units,
        "bytes": message.bytes,
        "url": message.url,
        "held": "yes" if message.held else "no",
        "state": SegmentChange.CLOSED.value,
        "stored_at": now,
    }
    return Writes(updates=[(RECORDINGS, UpdateOne(key, {"$setOnInsert": doc}, upsert=True))])


def overlapping(db: Db, asset: str, camera: str, start: datetime, end: datetime) -> list[dict[str, Any]]:
    """The kept segments of a camera that overlap ``[start, end)``, oldest first."""
    where = {
        "cam": camera_key(asset, camera),
        "sk": {"$lt": time_prefix(end)},
        "ek": {"$gt": time_prefix(start)},
        "state": SegmentChange.CLOSED.value,
    }
    return list(db[RECORDINGS].find(where).sort("sk", 1).limit(MAX_SEGMENTS))


def log_clip(db: Db, entry: dict[str, Any]) -> None:
    """Append a clip request to the audit trail (who asked for which camera, range and format)."""
    db[CLIP_LOG].insert_one({**entry, "sk": sort_key(entry["at"], entry["id"])})
