"""HTTP routes of the object-events domain."""

from __future__ import annotations

from flask import Response

from services.backend.api.common import not_found
from services.backend.api.objects.models import ObjectPage, ObjectQuery
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from services.backend.store import objects, snapshots
from shared.contracts.events import ObjectEvent

api = Api("objects", "objects", "/api/v1/objects")


@api.route(
    "GET",
    "",
    summary="List object events (one per tracked object)",
    role=Role.VIEWER,
    query=ObjectQuery,
    response=ObjectPage,
)
def list_objects(query: ObjectQuery) -> ObjectPage:
    """Newest last-seen first unless sorted otherwise."""
    where = objects.conditions(
        labels=[v.value for v in query.label or []],
        assets=query.asset,
        cameras=query.camera,
        phases=[p.value for p in query.phase or []],
        min_score=query.min_score,
    )
    docs, after = objects.find_page(ctx().store.db, where=where, window=query.window(), limit=query.limit)
    return ObjectPage(items=[objects.to_event(d) for d in docs], next_cursor=query.next_cursor(after))


@api.route("GET", "/<event_id>", summary="One object event", role=Role.VIEWER, response=ObjectEvent)
def get_object(event_id: str) -> ObjectEvent:
    """Its newest state, with votes, trajectory and motion."""
    doc = objects.get(ctx().store.db, event_id=event_id)
    if doc is None:
        raise not_found("object event", event_id)
    return objects.to_event(doc)


snapshots_api = Api("snapshots", "events", "/api/v1/events")


@snapshots_api.route(
    "GET",
    "/<event_id>/snapshot",
    summary="JPEG crop of an object event's best-scored fix (event id or track id)",
    role=Role.VIEWER,
    media=("image/jpeg",),
)
def event_snapshot(event_id: str) -> Response:
    """By object event id, or by track id (the newest event of that track, as the event list groups by track).

    204 when the event is known but has no snapshot yet (its frame not seen), 404 when the event is unknown.
    """
    db = ctx().store.db
    doc = snapshots.get(db, event_id=event_id)
    if doc is None:
        event = objects.get(db, event_id=event_id) or objects.newest_of_track(db, object_id=event_id)
        if event is None:
            raise not_found("object event", event_id)
        doc = snapshots.get(db, event_id=str(event["_id"]))
        if doc is None:
            return Response(status=204)
    response = Response(bytes(doc["jpeg"]), mimetype="image/jpeg")
    response.headers["Cache-Control"] = "private, max-age=5"
    return response
