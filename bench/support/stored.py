"""Reading what the stack stored, as the benches do."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any


def stored_time(value: Any) -> datetime:
    """A stored time (a datetime, or nx-27017's naive ISO string in UTC) as an aware datetime."""
    if isinstance(value, str):
        value = datetime.fromisoformat(value)
    return value if value.tzinfo is not None else value.replace(tzinfo=UTC)
