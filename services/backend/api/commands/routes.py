"""HTTP routes of the commands domain."""

from __future__ import annotations

from services.backend.api.commands import service
from services.backend.api.commands.models import (
    CommandPage,
    CommandQuery,
    CommandRecord,
    PointRequest,
    TrackStartRequest,
    TrackStopRequest,
    ZoomRequest,
)
from services.backend.api.common import not_found
from services.backend.http.auth import current
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from shared.contracts.topics import CommandKind

api = Api("commands", "commands", "/api/v1/commands")
COMMAND_ERRORS = (404, 503)
"""No such asset or camera; the broker cannot take the command."""


@api.route("GET", "", summary="List commands (audit trail)", role=Role.VIEWER, query=CommandQuery, response=CommandPage)
def list_commands(query: CommandQuery) -> CommandPage:
    """Newest first unless sorted otherwise."""
    items, after = service.list_commands(db=ctx().store.db, query=query, window=query.window())
    return CommandPage(items=items, next_cursor=query.next_cursor(after))


@api.route("GET", "/<command_id>", summary="One command, its status and log", role=Role.VIEWER, response=CommandRecord)
def get_command(command_id: str) -> CommandRecord:
    """Status pending until acknowledged; timeout after the configured time without acknowledgement."""
    found = service.get_command(db=ctx().store.db, command_id=command_id)
    if found is None:
        raise not_found("command", command_id)
    return found


@api.route(
    "POST",
    "/zoom",
    summary="Set a camera's zoom",
    role=Role.OFFICER,
    body=ZoomRequest,
    response=CommandRecord,
    status=202,
    errors=COMMAND_ERRORS,
)
def zoom(body: ZoomRequest) -> CommandRecord:
    """Sent as a ZoomCommand."""
    return service.issue(context=ctx(), kind=CommandKind.ZOOM, request=body, user=current().username)


@api.route(
    "POST",
    "/point",
    summary="Point a camera at a location or pixel",
    role=Role.OFFICER,
    body=PointRequest,
    response=CommandRecord,
    status=202,
    errors=COMMAND_ERRORS,
)
def point(body: PointRequest) -> CommandRecord:
    """Sent as a PointCommand."""
    return service.issue(context=ctx(), kind=CommandKind.POINT, request=body, user=current().username)


@api.route(
    "POST",
    "/track/start",
    summary="Start tracking a box drawn on the video",
    role=Role.OFFICER,
    body=TrackStartRequest,
    response=CommandRecord,
    status=202,
    errors=COMMAND_ERRORS,
)
def track_start(body: TrackStartRequest) -> CommandRecord:
    """Sent as a TrackStartCommand; the acknowledgement carries the new track id."""
    return service.issue(context=ctx(), kind=CommandKind.TRACK_START, request=body, user=current().username)


@api.route(
    "POST",
    "/track/stop",
    summary="Stop a track",
    role=Role.OFFICER,
    body=TrackStopRequest,
    response=CommandRecord,
    status=202,
    errors=COMMAND_ERRORS,
)
def track_stop(body: TrackStopRequest) -> CommandRecord:
    """Sent as a TrackStopCommand."""
    return service.issue(context=ctx(), kind=CommandKind.TRACK_STOP, request=body, user=current().username)
