"""HTTP routes of the alerts domain."""

from __future__ import annotations

from services.backend.api.alerts import service
from services.backend.api.alerts.models import AlertPage, AlertQuery
from services.backend.api.common import not_found
from services.backend.http.auth import current
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from services.backend.store import alerts
from shared.contracts.events import Alert

api = Api("alerts", "alerts", "/api/v1/alerts")


@api.route("GET", "", summary="List alerts", role=Role.VIEWER, query=AlertQuery, response=AlertPage)
def list_alerts(query: AlertQuery) -> AlertPage:
    """Newest first unless sorted otherwise; ``open=true`` for those not yet acknowledged."""
    items, after = service.list_alerts(db=ctx().store.db, query=query, window=query.window())
    return AlertPage(items=items, next_cursor=query.next_cursor(after))


@api.route("GET", "/<alert_id>", summary="One alert", role=Role.VIEWER, response=Alert)
def get_alert(alert_id: str) -> Alert:
    """The alert with its acknowledgement, if any."""
    doc = alerts.get(ctx().store.db, alert_id=alert_id)
    if doc is None:
        raise not_found("alert", alert_id)
    return alerts.to_alert(doc)


@api.route("POST", "/<alert_id>/ack", summary="Acknowledge an alert", role=Role.OFFICER, response=Alert, errors=(409,))
def acknowledge_alert(alert_id: str) -> Alert:
    """Records who acknowledged it and when; pushed on the live stream and published on MQTT."""
    return service.acknowledge(context=ctx(), alert_id=alert_id, user=current().username)
