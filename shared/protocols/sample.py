"""Building normalized telemetry samples: deterministic ids, asset names and time conversions."""

from __future__ import annotations

import hashlib
import logging
import math
import re
from collections import defaultdict
from collections.abc import Sequence
from datetime import UTC, datetime, timedelta
from types import UnionType
from typing import Any, get_args

from pydantic import BaseModel, TypeAdapter, ValidationError

from shared.contracts.base import utc_now
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Problem, ProtocolError

logger = logging.getLogger(__name__)

EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
_NOT_NAME = re.compile(r"[^A-Za-z0-9_-]+")


_SAMPLES = TypeAdapter(list[Telemetry])


def _nested_models() -> dict[str, TypeAdapter[list[Any]]]:
    """Each ``Telemetry`` field holding one contract model (or None): a validator of a list of them."""
    out: dict[str, TypeAdapter[list[Any]]] = {}
    for name, info in Telemetry.model_fields.items():
        kinds = get_args(info.annotation) if isinstance(info.annotation, UnionType) else (info.annotation,)
        models = [k for k in kinds if isinstance(k, type) and issubclass(k, BaseModel)]
        if len(models) == 1:
            out[name] = TypeAdapter(list[models[0]])  # type: ignore[valid-type]
    return out


_NESTED = _nested_models()
PROBE_ROWS = 64
"""Rows looked at first to tell whether a nested field repeats enough to be worth sharing."""


def sample_id(asset: str, source: TelemetrySource, sample_time: datetime) -> str:
    """A message id fixed by what the sample is, so that reading the same file twice stores it once."""
    utc = sample_time if sample_time.tzinfo is UTC else sample_time.astimezone(UTC)
    key = f"{asset}|{source.value}|{utc.isoformat()}"
    return hashlib.sha256(key.encode()).hexdigest()[:32]


def validate_samples(
    rows: Sequence[dict[str, Any]], places: Sequence[tuple[int | None, int | None]], fmt: str
) -> tuple[list[Telemetry], list[Problem]]:
    """Samples of many field dicts, validated by the contract in one call (twice as fast as one by one).

    ``places`` holds each row's (byte offset, line) for the problem of a row the contract refuses; the
    others are kept. Every sample gets the same production ``timestamp``, now.
    """
    now = utc_now()
    for row in rows:
        row.setdefault("timestamp", now)
    _share_nested(rows)
    try:
        return _SAMPLES.validate_python(rows), []
    except ValidationError as exc:
        refused: dict[int, list[str]] = defaultdict(list)
        for error in exc.errors():
            index, *where = error["loc"]
            refused[int(index)].append(f"{'.'.join(map(str, where))}: {error['msg']}")
    problems = []
    for index in sorted(refused):
        offset, line = places[index]
        problems.append(Problem(f"values out of range: {'; '.join(refused[index])}", offset=offset, line=line, fmt=fmt))
    kept = [row for i, row in enumerate(rows) if i not in refused]
    return _SAMPLES.validate_python(kept), problems


def _share_nested(rows: Sequence[dict[str, Any]]) -> None:
    """Replace the rows' nested model dicts (camera, gimbal...) by models built once per distinct value set.

    A flight log repeats most of them (a fixed zoom, a gimbal held still): each distinct set is validated
    once, and the contract then takes the built model as it is. A field with any set the contract refuses
    is left as dicts, for the validation of the rows to report it where it is, as it would without this.
    """
    for name, adapter in _NESTED.items():
        seen = len(_keys(rows[:PROBE_ROWS], name))
        if not seen or seen * 2 > min(len(rows), PROBE_ROWS):
            continue  # not there, or mostly distinct values (a position, an attitude): nothing to share
        where = _keys(rows, name)
        try:
            built = adapter.validate_python([rows[found[0]][name] for found in where.values()])
        except ValidationError:
            continue
        for model, found in zip(built, where.values(), strict=True):
            for i in found:
                rows[i][name] = model


def _keys(rows: Sequence[dict[str, Any]], name: str) -> dict[tuple[Any, ...], list[int]]:
    """The rows holding each distinct dict (keys and values) in field ``name``.

    Values equal to each other give the same model (1 and 1.0, ``"msl"`` and ``AltitudeReference.MSL``),
    except 0.0 and -0.0: the signs of zeros are part of the key.
    """
    where: dict[tuple[Any, ...], list[int]] = {}
    for i, row in enumerate(rows):
        value = row.get(name)
        if type(value) is dict:
            key: tuple[Any, ...] = tuple(value.items())
            if 0.0 in value.values():
                key += tuple(math.copysign(1.0, v) for v in value.values() if type(v) is float and v == 0.0)
            where.setdefault(key, []).append(i)
    return where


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
