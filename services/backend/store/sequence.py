"""The store-wide stream sequence: a counter document incremented atomically, a block at a time."""

from __future__ import annotations

from typing import Any

from pymongo import ReturnDocument
from pymongo.database import Database

COUNTERS = "counters"
STREAM = "stream"


def allocate(db: Database[dict[str, Any]], count: int) -> int:
    """Reserve ``count`` consecutive sequence numbers; returns the first (numbers start at 1)."""
    if count <= 0:
        raise ValueError("allocate at least one sequence number")
    doc = db[COUNTERS].find_one_and_update(
        {"_id": STREAM}, {"$inc": {"value": count}}, upsert=True, return_document=ReturnDocument.AFTER
    )
    return int(doc["value"]) - count + 1 if doc else 1


def current(db: Database[dict[str, Any]]) -> int:
    """The highest sequence number handed out so far (0 before any)."""
    doc = db[COUNTERS].find_one({"_id": STREAM})
    return int(doc["value"]) if doc else 0
