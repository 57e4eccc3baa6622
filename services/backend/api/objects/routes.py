"""HTTP routes of the object-events domain."""

from __future__ import annotations

from flask import Response

from services.backend.api.common import not_found
from services.backend.api.objects.models import ObjectPage, ObjectQuery
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from services.backend.store import object_events, snapshots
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
    where = object_events.conditions(
        labels=[v.value for v in query.label or []],
        assets=query.asset,
        cameras=query.camera,
        phases=[p.value for p in query.phase or []],
        min_score=query.min_score,
    )
    docs, after = object_events.find_page(ctx().store.db, where=where, window=query.window(), limit=query.limit)
    return ObjectPage(items=[object_events.to_event(d) for d in docs], next_cursor=query.next_cursor(after))


@api.route("GET", "/<event_id>", summary="One object event", role=Role.VIEWER, response=ObjectEvent)
def get_object(event_id: str) -> ObjectEvent:
    """Its newest state, with votes, trajectory and motion."""
    doc = object_events.get(ctx().store.db, event_id=event_id)
    if doc is None:
        raise not_found("object event", event_id)
    return object_events.to_event(doc)


snapshots_api = Api("snapshots", "events", "/api/v1/events")
SNAPSHOT_MEDIA = ("image/jpeg",)


@api.route(
    "GET",
    "/<event_id>/snapshot",
    summary="JPEG crop of an object's best-scored fix (object event id or track id)",
    role=Role.VIEWER,
    media=SNAPSHOT_MEDIA,
)
def object_snapshot(event_id: str) -> Response:
    """By object event id, or by track id (the newest event of that track, as the event list groups by track).

    204 when the event is known but has no snapshot yet (its frame not seen), 404 when the event is unknown.
    """
    return _snapshot(event_id)


@snapshots_api.route(
    "GET",
    "/<event_id>/snapshot",
    summary="The same as /api/v1/objects/{id}/snapshot, kept for C2 clients written against it",
    role=Role.VIEWER,
    media=SNAPSHOT_MEDIA,
)
def event_snapshot(event_id: str) -> Response:
    """The old path of :func:`object_snapshot` (it never took a fix id, as the rest of /api/v1/events does)."""
    return _snapshot(event_id)


def _snapshot(event_id: str) -> Response:
    """The snapshot response of an object event id or track id."""
    db = ctx().store.db
    doc = snapshots.get(db, event_id=event_id)
    if doc is None:
        event = object_events.get(db, event_id=event_id) or object_events.newest_of_track(db, object_id=event_id)
        if event is None:
            raise not_found("object event", event_id)
        doc = snapshots.get(db, event_id=str(event["_id"]))
        if doc is None:
            return Response(status=204)
    response = Response(bytes(doc["jpeg"]), mimetype="image/jpeg")
    response.headers["Cache-Control"] = "private, max-age=5"
    return response
