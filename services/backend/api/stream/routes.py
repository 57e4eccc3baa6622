"""HTTP route of the live stream."""

from __future__ import annotations

from flask import Response, request

from services.backend.api.stream.models import StreamQuery
from services.backend.http.context import ctx
from services.backend.http.errors import ApiError
from services.backend.http.routing import Api
from services.backend.live import sse
from services.backend.live.channels import CHANNELS
from services.backend.security.principals import Role

api = Api("stream", "stream", "/api/v1")
EVENT_STREAM = "text/event-stream"


def _resume_point(query: StreamQuery) -> int | None:
    header = request.headers.get("Last-Event-ID")
    if header is None or not header.strip():
        return query.last_event_id
    if not header.strip().isdigit() or len(header) > 20:
        raise ApiError(400, "invalid_last_event_id", "Last-Event-ID must be a stream id (a whole number)")
    return int(header)


@api.route(
    "GET",
    "/stream",
    summary="Live updates as Server-Sent Events",
    role=Role.VIEWER,
    query=StreamQuery,
    media=(EVENT_STREAM,),
    token_in_query=True,
)
def stream(query: StreamQuery) -> Response:
    """Each event's id is the store sequence; reconnect with Last-Event-ID to get what was missed."""
    context = ctx()
    resume = _resume_point(query)
    after = context.hub.head if resume is None else min(resume, context.hub.head)
    channels = query.channels or sorted(CHANNELS)
    body = sse.events(
        context.hub,
        after=after,
        channels=channels,
        keepalive_s=context.settings.stream_keepalive_s,
        metrics=context.metrics,
    )
    response = Response(body, mimetype=EVENT_STREAM)
    response.headers["Cache-Control"] = "no-cache"
    response.headers["X-Accel-Buffering"] = "no"
    return response
