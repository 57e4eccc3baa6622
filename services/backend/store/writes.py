"""A batch of writes built from messages, applied idempotently: inserts keyed by id, ordered updates."""

from __future__ import annotations

import logging
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

from pymongo import UpdateOne
from pymongo.database import Database
from pymongo.errors import BulkWriteError

logger = logging.getLogger(__name__)

DUPLICATE_KEY = 11000


@dataclass
class Writes:
    """What one batch writes.

    ``streamed`` documents are appended to a live-stream channel and get a sequence number before they
    are written; ``inserts`` are appended without one; ``updates`` are applied in order per collection.
    """

    streamed: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    inserts: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    updates: list[tuple[str, UpdateOne]] = field(default_factory=list)

    def extend(self, other: Writes) -> None:
        """Add another batch's writes after these."""
        self.streamed += other.streamed
        self.inserts += other.inserts
        self.updates += other.updates

    def number(self, first_seq: int) -> None:
        """Give the streamed documents consecutive sequence numbers from ``first_seq``."""
        for offset, (_, doc) in enumerate(self.streamed):
            doc["seq"] = first_seq + offset


def _only_duplicates(exc: BulkWriteError) -> bool:
    errors = exc.details.get("writeErrors", [])
    return (
        bool(errors)
        and all(e.get("code") == DUPLICATE_KEY for e in errors)
        and not exc.details.get("writeConcernErrors")
    )


def insert_idempotent(db: Database[dict[str, Any]], collection: str, docs: list[dict[str, Any]]) -> int:
    """Insert ``docs`` unordered; documents already stored (same ``_id``) are skipped. Returns how many were new."""
    if not docs:
        return 0
    try:
        return len(db[collection].insert_many(docs, ordered=False).inserted_ids)
    except BulkWriteError as exc:
        if not _only_duplicates(exc):
            raise
        return int(exc.details.get("nInserted", 0))


def update_in_order(db: Database[dict[str, Any]], collection: str, ops: list[UpdateOne]) -> None:
    """Apply ``ops`` in order; an upsert that lost a race (duplicate key) is skipped and the rest go on."""
    start = 0
    while start < len(ops):
        try:
            db[collection].bulk_write(ops[start:], ordered=True)
            return
        except BulkWriteError as exc:
            if not _only_duplicates(exc):
                raise
            start += int(exc.details["writeErrors"][0]["index"]) + 1


def apply(db: Database[dict[str, Any]], writes: Writes) -> int:
    """Updates first (so a streamed entry never precedes the state it announces), then inserts."""
    by_coll: OrderedDict[str, list[UpdateOne]] = OrderedDict()
    for name, op in writes.updates:
        by_coll.setdefault(name, []).append(op)
    for name, ops in by_coll.items():
        update_in_order(db, name, ops)
    inserted = 0
    grouped: OrderedDict[str, list[dict[str, Any]]] = OrderedDict()
    for name, doc in writes.inserts + writes.streamed:
        grouped.setdefault(name, []).append(doc)
    for name, docs in grouped.items():
        inserted += insert_idempotent(db, name, docs)
    return inserted
