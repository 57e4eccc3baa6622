"""Alert queries and acknowledgement: stored with who and when, streamed live, published on MQTT."""

from __future__ import annotations

import logging

import paho.mqtt.client as mqtt

from services.backend.api.alerts.models import AlertQuery
from services.backend.http.context import BackendContext
from services.backend.http.errors import ApiError
from services.backend.store import alerts
from services.backend.store.database import Db
from services.backend.store.query import Window
from services.backend.store.sequence import allocate
from shared.contracts import topics
from shared.contracts.base import utc_now
from shared.contracts.events import Alert

logger = logging.getLogger(__name__)

SERVICE = "backend"


def list_alerts(*, db: Db, query: AlertQuery, window: Window) -> tuple[list[Alert], str | None]:
    """A page of alerts and the key to continue after."""
    where = alerts.conditions(
        kinds=[k.value for k in query.kind or []],
        severities=[s.value for s in query.severity or []],
        open_only=query.open,
    )
    docs, after = alerts.find_page(db, where=where, window=window, limit=query.limit)
    return [alerts.to_alert(d) for d in docs], after


def acknowledge(*, context: BackendContext, alert_id: str, user: str) -> Alert:
    """Acknowledge an open alert; 404 when unknown, 409 when acknowledged already."""
    db = context.store.db
    doc = alerts.acknowledge(db, alert_id=alert_id, user=user, now=utc_now())
    if doc is None:
        if alerts.get(db, alert_id=alert_id) is None:
            raise ApiError(404, "not_found", f"no alert {alert_id!r}"[:200])
        raise ApiError(409, "acknowledged", "the alert is acknowledged already")
    db[alerts.ALERT_LOG].insert_one(alerts.ack_entry(doc, allocate(db, 1)))
    context.hub.wake()
    alert = alerts.to_alert(doc)
    logger.info("%s acknowledged alert %s (%s)", user, alert.id, alert.kind.value)
    bus = context.bus
    if bus is not None and bus.connected:
        info = bus.publish(topics.alerts(SERVICE), alert)
        if info.rc != mqtt.MQTT_ERR_SUCCESS:
            logger.warning("acknowledgement of %s not published: %s", alert.id, mqtt.error_string(info.rc))
    return alert
