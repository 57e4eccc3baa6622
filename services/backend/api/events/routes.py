"""HTTP routes of the events domain."""

from __future__ import annotations

from flask import Response

from services.backend.api.common import not_found
from services.backend.api.events import service
from services.backend.api.events.models import EventFormatQuery, EventPage, EventQuery
from services.backend.http import formats
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from shared.contracts.localization import LocalizedObject

api = Api("events", "events", "/api/v1/events")


@api.route(
    "GET",
    "",
    summary="List events (localized objects) with filters; JSON, GeoJSON or CSV",
    role=Role.VIEWER,
    query=EventQuery,
    response=EventPage,
    media=("application/json", formats.GEOJSON, formats.CSV),
)
def list_events(query: EventQuery) -> EventPage | Response:
    """Filters, cursor pagination and sorting; ``format=csv`` exports every match, or ``limit`` of them when given
    (at most ``csv_max_rows`` either way)."""
    context = ctx()
    chosen = formats.wanted(query.format, ("json", "geojson", "csv"))
    window = query.window()
    if chosen == "csv":
        cap = context.settings.csv_max_rows
        rows = service.export_rows(
            db=context.store.db,
            query=query,
            window=window,
            max_rows=min(query.limit, cap) if "limit" in query.model_fields_set else cap,
        )
        return formats.csv_response(service.CSV_COLUMNS, rows, "events.csv")
    items, after = service.list_events(db=context.store.db, query=query, window=window)
    if chosen == "geojson":
        return formats.feature_collection([service.feature(e) for e in items], query.next_cursor(after))
    return EventPage(items=items, next_cursor=query.next_cursor(after))


@api.route(
    "GET",
    "/<event_id>",
    summary="One event by id",
    role=Role.VIEWER,
    query=EventFormatQuery,
    response=LocalizedObject,
    media=("application/json", formats.GEOJSON),
)
def get_event(event_id: str, query: EventFormatQuery) -> LocalizedObject | Response:
    """JSON, or a GeoJSON Feature."""
    event = service.get_event(db=ctx().store.db, event_id=event_id)
    if event is None:
        raise not_found("event", event_id)
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        return formats.geojson(service.feature(event))
    return event
