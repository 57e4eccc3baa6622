"""Opaque page cursors: the sort key to continue after, the direction, and a fingerprint of the filters."""

from __future__ import annotations

import base64
import hashlib
import json
from typing import Any

from pydantic import BaseModel

from services.backend.http.errors import ApiError

NOT_FILTERS = frozenset({"cursor", "limit", "format", "access_token"})


def fingerprint(query: BaseModel) -> str:
    """A short hash of the filters (so a cursor is only valid with the query that produced it)."""
    filters = query.model_dump(mode="json", exclude=set(NOT_FILTERS) & set(type(query).model_fields))
    return hashlib.sha256(json.dumps(filters, sort_keys=True).encode()).hexdigest()[:16]


def encode(key: str, query: BaseModel) -> str:
    """The cursor of the page after ``key``."""
    raw = json.dumps({"k": key, "f": fingerprint(query)}, separators=(",", ":")).encode()
    return base64.urlsafe_b64encode(raw).decode().rstrip("=")


def decode(cursor: str | None, query: BaseModel) -> str | None:
    """The key a cursor continues after; 400 ``invalid_cursor`` when it is malformed or from other filters."""
    if cursor is None:
        return None
    try:
        data: Any = json.loads(base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)))
        key = data["k"]
        mark = data["f"]
    except (ValueError, KeyError, TypeError) as exc:
        raise ApiError(400, "invalid_cursor", "the cursor is malformed") from exc
    if not isinstance(key, str) or not isinstance(mark, str) or len(key) > 512:
        raise ApiError(400, "invalid_cursor", "the cursor is malformed")
    if mark != fingerprint(query):
        raise ApiError(400, "invalid_cursor", "the cursor belongs to a query with other filters or sorting")
    return key
