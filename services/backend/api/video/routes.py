"""HTTP routes of live video: WHEP signalling (RFC 9725) under ``/whep``, proxied to the camera's ingest.

The workstation reaches video on its own origin (the CSP keeps ``connect-src 'self'``) with the officer's
token; the back end forwards to the ingest endpoint each camera's status names, with its own token.
"""

from __future__ import annotations

from flask import Response

from services.backend.api.video import service
from services.backend.http.context import ctx
from services.backend.http.routing import Api, Upload
from services.backend.security.principals import Role

api = Api("video", "video")
SDP = "application/sdp"
TRICKLE = "application/trickle-ice-sdpfrag"
UPSTREAM_ERRORS = (502, 503, 504)
"""The camera's ingest is unreachable or refused the back end (502), busy (503), or too slow (504)."""


@api.route(
    "POST",
    "/whep/<asset>/<camera>",
    summary="Watch a camera: a WHEP SDP offer, answered by the ingest that serves it",
    role=Role.VIEWER,
    upload=(SDP,),
    status=201,
    errors=UPSTREAM_ERRORS,
    media=(SDP,),
)
def offer(asset: str, camera: str, upload: Upload) -> Response:
    """201 with the SDP answer and the session's Location on this origin."""
    context = ctx()
    endpoint = service.endpoint(context.store.db, asset, camera)
    reply = service.forward(context.settings, "POST", endpoint, upload.data, SDP)
    if reply.status != 201:
        raise service.refusal(reply, f"{asset}/{camera}")
    session = service.session_of(endpoint, reply.headers.get("Location"))
    headers = {"Location": f"/whep/{asset}/{camera}/{session}"}  # names checked by service.endpoint
    if "ETag" in reply.headers:
        headers["ETag"] = reply.headers["ETag"]
    return Response(reply.body, status=201, mimetype=SDP, headers=headers)


@api.route(
    "PATCH",
    "/whep/<asset>/<camera>/<session>",
    summary="Trickle ICE candidates to a video session (when its ingest takes them)",
    role=Role.VIEWER,
    upload=(TRICKLE,),
    status=204,
    errors=UPSTREAM_ERRORS,
)
def trickle(asset: str, camera: str, session: str, upload: Upload) -> Response:
    """The ingest's own success (204, or 200 with an SDP fragment), else its refusal."""
    context = ctx()
    url = service.session_url(service.endpoint(context.store.db, asset, camera), session)
    reply = service.forward(context.settings, "PATCH", url, upload.data, TRICKLE)
    if not 200 <= reply.status < 300:
        raise service.refusal(reply, f"{asset}/{camera}")
    return Response(reply.body or None, status=reply.status, content_type=reply.content_type)


@api.route(
    "DELETE",
    "/whep/<asset>/<camera>/<session>",
    summary="Stop watching: end a video session",
    role=Role.VIEWER,
    status=204,
    errors=UPSTREAM_ERRORS,
)
def leave(asset: str, camera: str, session: str) -> None:
    """204 once the ingest has ended the session."""
    context = ctx()
    url = service.session_url(service.endpoint(context.store.db, asset, camera), session)
    reply = service.forward(context.settings, "DELETE", url, None, None)
    if not 200 <= reply.status < 300:
        raise service.refusal(reply, f"{asset}/{camera}")
