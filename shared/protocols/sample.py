"""Building normalized telemetry samples: deterministic ids, asset names and time conversions."""

from __future__ import annotations

import hashlib
import logging
import re
from datetime import UTC, datetime, timedelta

from pydantic import ValidationError

from shared.contracts.telemetry import TelemetrySource
from shared.protocols.errors import ProtocolError

logger = logging.getLogger(__name__)

EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
_NOT_NAME = re.compile(r"[^A-Za-z0-9_-]+")


def sample_id(asset: str, source: TelemetrySource, sample_time: datetime) -> str:
    """A message id fixed by what the sample is, so that reading the same file twice stores it once."""
    key = f"{asset}|{source.value}|{sample_time.astimezone(UTC).isoformat()}"
    return hashlib.sha256(key.encode()).hexdigest()[:32]


def asset_name(text: str) -> str:
    """A valid asset name (one topic level) made from free text such as a file name."""
    name = _NOT_NAME.sub("_", text).strip("_")[:64]
    return name or "asset"


def from_unix_us(us: int, *, fmt: str, offset: int | None = None, line: int | None = None) -> datetime:
    """UTC datetime of microseconds since 1970; raises ProtocolError outside years 1970-9999."""
    try:
        return EPOCH + timedelta(microseconds=us)
    except OverflowError as exc:
        raise ProtocolError(f"time stamp {us} us is out of range", offset=offset, line=line, fmt=fmt) from exc


def to_unix_us(t: datetime) -> int:
    """Microseconds since 1970 of an aware datetime."""
    delta = t - EPOCH
    return (delta.days * 86_400 + delta.seconds) * 1_000_000 + delta.microseconds


def validation_detail(exc: ValidationError) -> str:
    """A one-line summary of what a contract refused: "field: reason; ..."."""
    return "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
