"""The Flask application factory: blueprints, errors, security headers, metrics, the OpenAPI document."""

from __future__ import annotations

import json
import time

from flask import Flask, Response, g, request

from services.backend.api.alerts.routes import api as alerts_api
from services.backend.api.assets.routes import api as assets_api
from services.backend.api.basemaps.routes import api as basemaps_api
from services.backend.api.commands.routes import api as commands_api
from services.backend.api.events.routes import api as events_api
from services.backend.api.objects.routes import api as objects_api
from services.backend.api.objects.routes import snapshots_api
from services.backend.api.obstacles.routes import api as obstacles_api
from services.backend.api.overlays.routes import api as overlays_api
from services.backend.api.recordings.routes import api as recordings_api
from services.backend.api.stream.routes import api as stream_api
from services.backend.api.system.routes import api as system_api
from services.backend.api.system.routes import web as web_api
from services.backend.api.tracks.routes import api as tracks_api
from services.backend.api.users.routes import api as users_api
from services.backend.api.video.routes import api as video_api
from services.backend.api.zones.routes import api as zones_api
from services.backend.http import errors
from services.backend.http.context import EXTENSION, BackendContext
from services.backend.http.openapi import document
from services.backend.http.routing import Api, RouteSpec

API_VERSION = "1.0.0"
TITLE = "INUS back end"
APIS: tuple[Api, ...] = (
    users_api,
    assets_api,
    events_api,
    tracks_api,
    obstacles_api,
    commands_api,
    objects_api,
    recordings_api,
    snapshots_api,
    zones_api,
    alerts_api,
    basemaps_api,
    overlays_api,
    stream_api,
    video_api,
    system_api,
    web_api,
)
MAX_BODY_BYTES = 1024 * 1024
METRIC_METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})
"""HTTP methods with a label of their own in the latency metric; any other is ``other`` (a client's made-up
methods must not grow the label set without bound)."""


def route_specs() -> list[RouteSpec]:
    """Every route of the application."""
    return [spec for api in APIS for spec in api.specs]


def content_security_policy(img: list[str]) -> str:
    """The CSP: no inline script, nothing framed, extra image sources as configured; connections to this origin only
    (live video too: its WHEP signalling goes through the back end's own ``/whep`` proxy)."""
    directives = {
        "default-src": ["'self'"],
        "script-src": ["'self'"],
        "style-src": ["'self'", "'unsafe-inline'"],
        "img-src": ["'self'", "data:", "blob:", *img],
        "connect-src": ["'self'"],
        "media-src": ["'self'", "blob:", "mediastream:"],
        "font-src": ["'self'", "data:"],
        "object-src": ["'none'"],
        "base-uri": ["'self'"],
        "form-action": ["'self'"],
        "frame-ancestors": ["'none'"],
    }
    return "; ".join(f"{name} {' '.join(values)}" for name, values in directives.items())


def create_app(context: BackendContext) -> Flask:
    """A Flask application serving ``context``."""
    app = Flask(__name__, static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = MAX_BODY_BYTES
    app.extensions[EXTENSION] = context
    for api in APIS:
        app.register_blueprint(api.blueprint)
    app.config["INUS_OPENAPI"] = json.dumps(document(route_specs(), title=TITLE, version=API_VERSION))
    errors.register(app)
    csp = content_security_policy(context.settings.csp_img_src)
    http = context.metrics.http

    @app.before_request
    def _start() -> None:
        g.started = time.perf_counter()

    @app.after_request
    def _finish(response: Response) -> Response:
        headers = response.headers
        headers["Content-Security-Policy"] = csp
        headers["X-Content-Type-Options"] = "nosniff"
        headers["X-Frame-Options"] = "DENY"
        headers["Referrer-Policy"] = "no-referrer"
        headers["Cross-Origin-Opener-Policy"] = "same-origin"
        if request.path.startswith(("/api/", "/health", "/whep/")) and "Cache-Control" not in headers:
            headers["Cache-Control"] = "no-store"
        rule = request.url_rule.rule if request.url_rule is not None else "unmatched"
        started = g.get("started")
        if started is not None:
            method = request.method if request.method in METRIC_METHODS else "other"
            http.labels(method, rule, str(response.status_code)).observe(time.perf_counter() - started)
        return response

    return app
