"""Health, Prometheus metrics, the OpenAPI document, and the web workstation (static, no traversal)."""

from __future__ import annotations

from pathlib import Path

from flask import Response, current_app, send_from_directory
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from werkzeug.exceptions import NotFound

from services.backend.api.system.models import Check, Health
from services.backend.http.context import ctx
from services.backend.http.errors import ApiError
from services.backend.http.routing import Api, json_response

api = Api("system", "system")
web = Api("web", "web")
HTML = "text/html"


@api.route(
    "GET",
    "/health",
    summary="Health: database and broker reachable (503 otherwise)",
    role=None,
    response=Health,
    also=(503,),
)
def health() -> Response:
    """For load balancers and the stack's supervisor."""
    context = ctx()
    db_problem = context.store.problem()
    bus_problem = context.bus_problem()
    ok = db_problem is None and bus_problem is None
    body = Health(
        status="ok" if ok else "degraded",
        database=Check(ok=db_problem is None, detail=db_problem),
        broker=Check(ok=bus_problem is None, detail=bus_problem),
        ingest_pending=context.ingest_pending(),
    )
    return json_response(body, 200 if ok else 503)


@api.route("GET", "/metrics", summary="Prometheus metrics", role=None, media=(CONTENT_TYPE_LATEST.split(";")[0],))
def metrics() -> Response:
    """Messages ingested and rejected per kind, ingest lag, request latency, stream clients."""
    return Response(generate_latest(ctx().metrics.registry), mimetype=CONTENT_TYPE_LATEST)


@api.route("GET", "/api/v1/openapi.json", summary="This API's OpenAPI 3.1 document", role=None)
def openapi() -> Response:
    """Generated from the route table and the request and response models."""
    return Response(current_app.config["INUS_OPENAPI"], mimetype="application/json")


def _send(root: Path, path: str) -> Response:
    if not (root / "index.html").is_file():
        raise ApiError(404, "webui_not_built", "the web workstation is not built (make webui)")
    return send_from_directory(root, path, max_age=0 if path == "index.html" else 3600)


@web.route("GET", "/", summary="The web workstation", role=None, media=(HTML,))
def index() -> Response:
    """webui/dist/index.html."""
    return _send(ctx().settings.webui_dir, "index.html")


@web.route(
    "GET", "/<path:path>", summary="The web workstation's files (and its client-side routes)", role=None, media=(HTML,)
)
def webui_file(path: str) -> Response:
    """A file of webui/dist; paths without a file extension are client routes and get index.html."""
    if path.startswith("api/"):
        raise ApiError(404, "not_found", "no such API route")
    root = ctx().settings.webui_dir
    try:
        return _send(root, path)
    except NotFound:
        if "." in path.rsplit("/", 1)[-1]:
            raise
        return _send(root, "index.html")
