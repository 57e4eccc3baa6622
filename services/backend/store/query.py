"""Typed query pieces turned into MongoDB filters: never a raw dict from a request."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from pymongo.collection import Collection

from services.backend.store.keys import time_prefix


@dataclass(frozen=True, slots=True)
class Window:
    """A time range on the sort key, the cursor position and the direction of a page."""

    start: datetime | None = None
    end: datetime | None = None
    after: str | None = None
    descending: bool = True


@dataclass(frozen=True, slots=True)
class Box:
    """A lon/lat bounding box (not crossing the antimeridian)."""

    min_lon: float
    min_lat: float
    max_lon: float
    max_lat: float


def key_range(window: Window, field: str = "sk") -> dict[str, Any]:
    """``{field: {...}}`` for the window's time range and cursor, merged into one flat condition."""
    low = time_prefix(window.start) if window.start else None
    high = time_prefix(window.end) if window.end else None
    cond: dict[str, Any] = {}
    if window.descending:
        if window.after is not None:
            high = window.after if high is None else min(high, window.after)
        if low is not None:
            cond["$gte"] = low
        if high is not None:
            cond["$lt"] = high
    else:
        if window.after is not None and (low is None or window.after >= low):
            cond["$gt"] = window.after
        elif low is not None:
            cond["$gte"] = low
        if high is not None:
            cond["$lt"] = high
    return {field: cond} if cond else {}


def one_of(field: str, values: Sequence[str] | None) -> dict[str, Any]:
    """Equality on one value or ``$in`` on several; nothing when no values are given."""
    if not values:
        return {}
    if len(values) == 1:
        return {field: str(values[0])}
    return {field: {"$in": [str(v) for v in values]}}


def at_least(field: str, value: float | None) -> dict[str, Any]:
    """``field >= value`` when a value is given."""
    return {} if value is None else {field: {"$gte": float(value)}}


def inside(box: Box | None, prefix: str = "position") -> dict[str, Any]:
    """Latitude and longitude inside ``box``."""
    if box is None:
        return {}
    return {
        f"{prefix}.lat": {"$gte": float(box.min_lat), "$lte": float(box.max_lat)},
        f"{prefix}.lon": {"$gte": float(box.min_lon), "$lte": float(box.max_lon)},
    }


def page(
    coll: Collection[dict[str, Any]], conditions: dict[str, Any], window: Window, limit: int, field: str = "sk"
) -> tuple[list[dict[str, Any]], str | None]:
    """One page sorted on the key (stable: it ends with the id) and the key to continue after, if more."""
    query = {**conditions, **key_range(window, field)}
    docs = list(coll.find(query).sort(field, -1 if window.descending else 1).limit(limit + 1))
    more = len(docs) > limit
    docs = docs[:limit]
    return docs, (str(docs[-1][field]) if more and docs else None)


def scan(
    coll: Collection[dict[str, Any]], conditions: dict[str, Any], window: Window, chunk: int, field: str = "sk"
) -> Any:
    """Every matching document in key order, fetched ``chunk`` at a time (for exports)."""
    after = window.after
    while True:
        docs, after = page(coll, conditions, Window(window.start, window.end, after, window.descending), chunk, field)
        yield from docs
        if after is None:
            return
