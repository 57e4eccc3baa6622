"""Sort keys: one string per document that orders by (time, id) and serves time ranges and cursors."""

from __future__ import annotations

from datetime import UTC, datetime

MS_DIGITS = 13


def epoch_ms(t: datetime) -> int:
    """Milliseconds since 1970 (0 for anything earlier), the precision BSON dates keep."""
    return max(0, int(t.astimezone(UTC).timestamp() * 1000))


def time_prefix(t: datetime) -> str:
    """The key prefix of every document at time ``t`` (the bound for time-range filters)."""
    return f"{epoch_ms(t):0{MS_DIGITS}d}"


def sort_key(t: datetime, ident: str) -> str:
    """Zero-padded milliseconds then the id: string order is (time, id) order."""
    return time_prefix(t) + ident


def bucket(t: datetime, interval_s: float) -> int:
    """The downsampling bucket of time ``t`` for buckets ``interval_s`` long."""
    return int(epoch_ms(t) // int(interval_s * 1000))
