"""Turning contract messages into stored documents and back."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, TypeVar

from pydantic import BaseModel

from services.backend.store.keys import sort_key
from shared.contracts.base import Message

INTERNAL = frozenset({"_id", "sk", "seq", "stored_at"})
M = TypeVar("M", bound=BaseModel)


def message_doc(message: Message, *, key: datetime, seq: int | None, stored_at: datetime) -> dict[str, Any]:
    """A message as a document: ``_id`` is its id (idempotent), with sort key, stream sequence and store time."""
    doc = message.model_dump(mode="python", exclude={"id"})
    doc["_id"] = message.id
    doc["sk"] = sort_key(key, message.id)
    if seq is not None:
        doc["seq"] = seq
    doc["stored_at"] = stored_at
    return doc


def public(doc: dict[str, Any], extra: frozenset[str] = frozenset()) -> dict[str, Any]:
    """The document without storage fields, with ``_id`` renamed to ``id``."""
    out = {k: v for k, v in doc.items() if k not in INTERNAL and k not in extra}
    out["id"] = doc["_id"]
    return out


def to_model(model: type[M], doc: dict[str, Any], extra: frozenset[str] = frozenset()) -> M:
    """Validate a stored document as ``model``."""
    return model.model_validate(public(doc, extra))


def revive_times(doc: dict[str, Any] | None, fields: frozenset[str]) -> dict[str, Any] | None:
    """Make ``fields`` aware UTC datetimes again.

    nx-27017 stores a datetime given directly to ``$set`` as a naive ISO string (UTC); MongoDB keeps the
    date. Reading through this makes both look the same.
    """
    if doc is None:
        return None
    for name in fields:
        value = doc.get(name)
        if isinstance(value, str):
            try:
                value = datetime.fromisoformat(value)
            except ValueError:
                continue
        if isinstance(value, datetime) and value.tzinfo is None:
            doc[name] = value.replace(tzinfo=UTC)
        elif isinstance(value, datetime):
            doc[name] = value
    return doc
