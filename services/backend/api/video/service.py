"""The proxy's decisions: which WHEP endpoint serves a camera, its session ids, and upstream replies as errors."""

from __future__ import annotations

import logging
import re
from urllib.parse import urljoin, urlsplit

from services.backend.api.video.upstream import NotAllowed, Reply, Unreachable, check_allowed, exchange
from services.backend.config import BackendSettings
from services.backend.http.errors import ApiError
from services.backend.store import assets
from services.backend.store.database import Db
from shared.settings import env_name

logger = logging.getLogger(__name__)

_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
_SESSION = re.compile(r"^[A-Za-z0-9_-]{1,128}$")
TOKEN_VARIABLE = env_name(BackendSettings, "whep_upstream_token")
ORIGINS_VARIABLE = env_name(BackendSettings, "ingest_origins")


def endpoint(db: Db, asset: str, camera: str) -> str:
    """The camera's WHEP endpoint, as its asset's stored status reports it; 404 when it reports none."""
    doc = assets.get_asset(db, name=asset) if _NAME.match(asset) and _NAME.match(camera) else None
    cameras = doc.get("cameras") or [] if doc is not None else []
    url = next((c.get("whep_url") for c in cameras if c.get("camera") == camera), None)
    if not url:
        raise ApiError(404, "not_found", f"no live video for {asset}/{camera}")
    if urlsplit(url).scheme not in ("http", "https"):
        raise ApiError(502, "bad_gateway", f"{asset}/{camera} reports a video endpoint that is not HTTP")
    return str(url).rstrip("/")


def session_url(endpoint_url: str, session: str) -> str:
    """Where a session of ``endpoint_url`` lives upstream; 404 for a malformed session id."""
    if not _SESSION.match(session):
        raise ApiError(404, "not_found", "no such video session")
    return f"{endpoint_url}/{session}"


def session_of(endpoint_url: str, location: str | None) -> str:
    """The session id in an upstream ``Location``: the one path segment it adds to the endpoint; else 502."""
    resolved = urljoin(endpoint_url, location) if location else ""
    prefix = endpoint_url + "/"
    session = resolved[len(prefix) :] if resolved.startswith(prefix) else ""
    if not _SESSION.match(session):
        logger.warning("WHEP upstream %s answered an unusable Location %r", endpoint_url, location)
        raise ApiError(502, "bad_gateway", "the video server named its session in a way the proxy cannot follow")
    return session


def forward(settings: BackendSettings, method: str, url: str, body: bytes | None, content_type: str | None) -> Reply:
    """One request to the upstream with the back end's token and timeout; 502 or 504 when it does not answer."""
    allowed(settings, url)
    token = settings.whep_upstream_token.get_secret_value() if settings.whep_upstream_token is not None else None
    try:
        return exchange(
            method, url, body=body, content_type=content_type, token=token, timeout_s=settings.whep_upstream_timeout_s
        )
    except Unreachable as exc:
        logger.warning("WHEP upstream %s %s: %s", method, url, exc)
        if exc.timed_out:
            raise ApiError(504, "gateway_timeout", f"the video server did not answer in time ({exc})") from exc
        raise ApiError(502, "bad_gateway", "the video server is not reachable") from exc


def allowed(settings: BackendSettings, url: str) -> None:
    """502 (logged) unless ``url`` is on one of the back end's ``ingest_origins``: a status forged on the bus
    cannot send the officer's video requests, or the upstream token, anywhere else."""
    try:
        check_allowed(url, settings.ingest_origins)
    except NotAllowed as exc:
        logger.warning("refused to call %s: %s (%s)", url, exc, ORIGINS_VARIABLE)
        raise ApiError(502, "bad_gateway", "the camera's video server is not one this back end may call") from exc


def _text(reply: Reply) -> str:
    """The upstream's own explanation: the start of a text body, printable characters only."""
    if reply.content_type not in (None, "text/plain"):
        return ""
    text = reply.body[:200].decode("utf-8", "replace")
    return "".join(ch for ch in text if ch.isprintable()).strip()


def refusal(reply: Reply, what: str) -> ApiError:
    """The proxy's error for an upstream reply that is not the success expected (``what``: asset/camera)."""
    text = _text(reply)
    if reply.status in (401, 403):
        logger.warning("WHEP upstream of %s refused the back end (%d): check %s", what, reply.status, TOKEN_VARIABLE)
        return ApiError(502, "bad_gateway", f"the video server of {what} refused the back end's credentials")
    if reply.status == 503:
        headers = {"Retry-After": reply.headers["Retry-After"]} if "Retry-After" in reply.headers else None
        return ApiError(503, "video_unavailable", f"{what}: {text or 'the video server is busy'}", headers=headers)
    if reply.status == 404:
        return ApiError(404, "not_found", f"{what}: {text or 'unknown to the video server'}")
    if 400 <= reply.status < 500:
        headers = {"Allow": reply.headers["Allow"]} if "Allow" in reply.headers else None
        return ApiError(
            reply.status, "video_refused", f"{what}: {text or 'refused by the video server'}", headers=headers
        )
    logger.warning("WHEP upstream of %s answered %d", what, reply.status)
    return ApiError(502, "bad_gateway", f"the video server of {what} answered {reply.status}")
