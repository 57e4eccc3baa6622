"""Commands: build the contract message, store it (audit), publish it on MQTT, report its outcome."""

from __future__ import annotations

import logging
from datetime import timedelta
from typing import Any

import paho.mqtt.client as mqtt
from pydantic import BaseModel, ValidationError

from services.backend.api.commands.models import CommandLogEntry, CommandQuery, CommandRecord
from services.backend.http.context import BackendContext
from services.backend.http.errors import ApiError, invalid
from services.backend.store import assets, commands
from services.backend.store.database import Db
from services.backend.store.query import Window
from shared.contracts import topics
from shared.contracts.base import utc_now
from shared.contracts.registry import COMMAND_MODELS
from shared.contracts.topics import CommandKind

logger = logging.getLogger(__name__)

PUBLISH_WAIT_S = 2.0
_RECORD = frozenset(CommandRecord.model_fields) - {"id", "log"}
_ENTRY = frozenset(CommandLogEntry.model_fields)


def record(doc: dict[str, Any], log: list[dict[str, Any]] | None = None) -> CommandRecord:
    """A stored command as the API shows it."""
    fields = {k: v for k, v in doc.items() if k in _RECORD}
    entries = [CommandLogEntry.model_validate({k: v for k, v in e.items() if k in _ENTRY}) for e in log or []]
    return CommandRecord.model_validate({**fields, "id": doc["_id"], "log": entries})


def issue(*, context: BackendContext, kind: CommandKind, request: BaseModel, user: str) -> CommandRecord:
    """Send one command; 404 for an unknown asset or camera, 503 ``broker_unavailable`` if the broker cannot take it."""
    try:
        message = COMMAND_MODELS[kind].model_validate({**request.model_dump(), "issued_by": user})
    except ValidationError as exc:
        raise invalid(exc, "command") from exc
    db = context.store.db
    _check_target(db, message.asset, message.camera)  # type: ignore[attr-defined]
    now = utc_now()
    deadline = now + timedelta(seconds=context.settings.command_timeout_s)
    doc = commands.record_issued(db, command=message, kind=kind.value, deadline=deadline, now=now)
    context.metrics.commands.labels(kind=kind.value).inc()
    problem = _publish(context, topics.command(message.asset, message.camera, kind), message)  # type: ignore[attr-defined]
    context.hub.wake()
    if problem is not None:
        commands.mark_failed(db, command_id=message.id, reason=problem, now=utc_now())
        context.hub.wake()
        raise ApiError(503, "broker_unavailable", f"the command could not be sent: {problem}")
    logger.info("%s sent %s command %s to %s/%s", user, kind.value, message.id, doc["asset"], doc["camera"])
    return record(doc, commands.log_of(db, command_id=message.id))


def _check_target(db: Db, asset: str, camera: str) -> None:
    """404 unless ``asset`` is known and has reported ``camera`` in its status."""
    doc = assets.get_asset(db, name=asset)
    if doc is None:
        raise ApiError(404, "not_found", f"no asset {asset!r}")
    if not any(c.get("camera") == camera for c in doc.get("cameras") or []):
        raise ApiError(404, "not_found", f"asset {asset!r} has no camera {camera!r}")


def _publish(context: BackendContext, topic: str, message: Any) -> str | None:
    bus = context.bus
    if bus is None or not bus.connected:
        return "the back end is not connected to the broker"
    info = bus.publish(topic, message)
    if info.rc != mqtt.MQTT_ERR_SUCCESS:
        return f"publish failed ({mqtt.error_string(info.rc)})"
    try:
        info.wait_for_publish(PUBLISH_WAIT_S)
    except (RuntimeError, ValueError) as exc:
        return f"publish failed ({exc})"
    return None


def list_commands(*, db: Db, query: CommandQuery, window: Window) -> tuple[list[CommandRecord], str | None]:
    """A page of the command audit trail."""
    where = commands.conditions(
        assets=query.asset,
        cameras=query.camera,
        kinds=[k.value for k in query.kind or []],
        statuses=[s.value for s in query.status or []],
        issued_by=query.issued_by,
    )
    docs, after = commands.find_page(db, where=where, window=window, limit=query.limit)
    return [record(d) for d in docs], after


def get_command(*, db: Db, command_id: str) -> CommandRecord | None:
    """One command with its log."""
    doc = commands.get(db, command_id=command_id)
    return None if doc is None else record(doc, commands.log_of(db, command_id=command_id))
