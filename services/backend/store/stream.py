"""Reading the live-stream channels: entries with a sequence number in a range, across collections."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from services.backend.store.database import Db


def entries(
    db: Db, *, collections: Iterable[str], after: int, upto: int, limit: int
) -> list[tuple[int, str, dict[str, Any]]]:
    """(seq, collection, document) with ``after < seq <= upto``, in sequence order, at most ``limit``."""
    found: list[tuple[int, str, dict[str, Any]]] = []
    for name in collections:
        query = {"seq": {"$gt": int(after), "$lte": int(upto)}}
        for doc in db[name].find(query).sort("seq", 1).limit(limit):
            found.append((int(doc["seq"]), name, doc))
    found.sort(key=lambda item: item[0])
    return found[:limit]
