"""Turning raw MQTT messages into validated deliveries, using the contracts' topic registry."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from pydantic import ValidationError

from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.frames import FrameCodecError, decode_frame
from shared.contracts.registry import TOPICS, model_for
from shared.contracts.topics import ParsedTopic, TopicKind
from shared.contracts.usv import ScanCodecError, decode_scan


class TransientError(Exception):
    """Raised by a handler when it could not finish *for now* (e.g. the database is down).

    The bus keeps the message unacknowledged and retries the handler with backoff.
    """


class RejectedMessage(ValueError):
    """A message that does not match its topic's contract."""


@dataclass(frozen=True, slots=True)
class Delivery:
    """A validated message as handlers receive it."""

    topic: str
    parsed: ParsedTopic
    message: Message
    data: bytes | np.ndarray | None
    retained: bool
    received_at: float


def decode(topic: str, payload: bytes, retained: bool, received_at: float) -> Delivery:
    """Validate ``payload`` against the contract of ``topic``; raises :class:`RejectedMessage`."""
    try:
        parsed = topics.parse(topic)
    except topics.TopicError as exc:
        raise RejectedMessage(str(exc)) from exc
    data: bytes | np.ndarray | None = None
    try:
        if parsed.kind is TopicKind.FRAMES:
            message: Message
            message, data = decode_frame(payload)
        elif parsed.kind is TopicKind.LIDAR_SCANS:
            message, data = decode_scan(payload)
        else:
            message = model_for(parsed.kind, parsed.command).model_validate_json(payload)
    except ValidationError as exc:
        raise RejectedMessage(_summarize(exc)) from exc
    except (FrameCodecError, ScanCodecError, UnicodeDecodeError) as exc:
        raise RejectedMessage(str(exc)) from exc
    _check_topic_matches(parsed, message)
    return Delivery(topic, parsed, message, data, retained, received_at)


def _summarize(exc: ValidationError) -> str:
    errors = exc.errors(include_url=False)
    parts = [f"{'.'.join(str(p) for p in e['loc']) or '<root>'}: {e['msg']}" for e in errors[:5]]
    more = f" (+{len(errors) - 5} more)" if len(errors) > 5 else ""
    return "invalid payload: " + "; ".join(parts) + more


def _check_topic_matches(parsed: ParsedTopic, message: Message) -> None:
    """Refuse a payload whose asset/camera fields contradict the topic it came on."""
    for field in ("asset", "camera"):
        expected = getattr(parsed, field)
        actual = _field(message, field)
        if expected is not None and actual is not None and actual != expected:
            raise RejectedMessage(f"payload {field} {actual!r} does not match topic {field} {expected!r}")


def _field(message: Message, name: str) -> Any:
    """``message.name``, else ``message.frame.name``, else None."""
    value: Any = message
    for step in _path(type(message), name):
        value = getattr(value, step, None)
    return None if value is message else value


@lru_cache(maxsize=1024)
def _path(model: type[Message], name: str) -> tuple[str, ...]:
    """Where a model keeps the field ``name``: itself, its ``frame``, or nowhere (once per model, not per message:
    looking for a missing attribute on a pydantic model raises and catches an exception each time)."""
    if name in model.model_fields:
        return (name,)
    return ("frame", name) if "frame" in model.model_fields else ()


@lru_cache(maxsize=8192)
def route(topic: str) -> tuple[type[Message], int, bool]:
    """A publish topic's model, QoS and retain flag, from the registry; raises ``TopicError`` (cached)."""
    parsed = topics.parse(topics.validate_publish_topic(topic))
    return model_for(parsed.kind, parsed.command), qos_for(parsed.kind), retain_for(parsed.kind)


def qos_for(kind: TopicKind) -> int:
    """The QoS a kind of topic is published with."""
    return 1 if kind is TopicKind.COMMAND else TOPICS[kind].qos


def retain_for(kind: TopicKind) -> bool:
    """Whether a kind of topic is retained."""
    return False if kind is TopicKind.COMMAND else TOPICS[kind].retain
