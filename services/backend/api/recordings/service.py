"""Clips: the segments of a range fetched from the ingest that recorded them, cut and remuxed; GeoJSON of the
objects seen; every clip request written to the audit trail."""

from __future__ import annotations

import io
import logging
import uuid
from datetime import UTC, datetime
from typing import Any

from services.backend.api.video.service import allowed
from services.backend.api.video.upstream import Unreachable, fetch
from services.backend.config import BackendSettings
from services.backend.http.errors import ApiError
from services.backend.store import recordings
from services.backend.store.database import Db
from shared.contracts.events import ObjectEvent
from shared.media.clips import ClipFormat, ClipSegment, write_clip
from shared.media.errors import MediaError

logger = logging.getLogger(__name__)

MAX_SEGMENT_BYTES = 256 * 2**20


def _aware(t: datetime) -> datetime:
    return t if t.tzinfo is not None else t.replace(tzinfo=UTC)  # a store that reads dates back naive


def segments(db: Db, asset: str, camera: str, start: datetime, end: datetime) -> list[dict[str, Any]]:
    """The indexed segments of the range, their times aware."""
    docs = recordings.overlapping(db, asset, camera, start, end)
    for doc in docs:
        doc["start"], doc["end"] = _aware(doc["start"]), _aware(doc["end"])
    return docs


def _fetch(settings: BackendSettings, doc: dict[str, Any]) -> bytes:
    url = doc.get("url")
    if not url:
        raise ApiError(502, "bad_gateway", f"segment {doc['_id']} is not served by its ingest")
    allowed(settings, url)
    token = settings.whep_upstream_token.get_secret_value() if settings.whep_upstream_token is not None else None
    try:
        reply = fetch(url, token=token, timeout_s=settings.clip_fetch_timeout_s, max_bytes=MAX_SEGMENT_BYTES)
    except Unreachable as exc:
        logger.warning("recorded segment %s: %s", url, exc)
        if exc.timed_out:
            raise ApiError(504, "gateway_timeout", "the camera's ingest did not send a segment in time") from exc
        raise ApiError(502, "bad_gateway", "the camera's ingest is not reachable") from exc
    if reply.status != 200:
        logger.warning("recorded segment %s: ingest answered %d", url, reply.status)
        raise ApiError(502, "bad_gateway", f"the camera's ingest answered {reply.status} for a recorded segment")
    return reply.body


def clip(
    settings: BackendSettings, db: Db, asset: str, camera: str, start: datetime, end: datetime, fmt: ClipFormat
) -> tuple[bytes, datetime]:
    """The clip's bytes and the capture time of its first frame; 404 when nothing was recorded in the range."""
    if (end - start).total_seconds() > settings.clip_max_s:
        raise ApiError(400, "invalid_request", f"a clip is at most {settings.clip_max_s:g} s long")
    docs = segments(db, asset, camera, start, end)
    if not docs:
        raise ApiError(404, "not_found", f"nothing of {asset}/{camera} was recorded in that range")
    parts = [ClipSegment(doc["start"], _fetch(settings, doc)) for doc in docs]
    out = io.BytesIO()
    try:
        made = write_clip(parts, start, end, out, fmt)
    except MediaError as exc:
        raise ApiError(502, "bad_gateway", f"the recorded segments could not be cut: {exc}") from exc
    if made.start is None:
        raise ApiError(404, "not_found", f"no keyframe of {asset}/{camera} was recorded in that range")
    return out.getvalue(), made.start


def audit(db: Db, *, user: str, asset: str, camera: str, start: datetime, end: datetime, what: str, size: int) -> None:
    """Write who asked for which clip (or objects file) to the audit trail, and log it."""
    now = datetime.now(UTC)
    entry = {
        "id": uuid.uuid4().hex,
        "at": now,
        "user": user,
        "asset": asset,
        "camera": camera,
        "start": start,
        "end": end,
        "what": what,
        "bytes": size,
    }
    recordings.log_clip(db, entry)
    logger.info("%s exported %s of %s/%s from %s to %s", user, what, asset, camera, start.isoformat(), end.isoformat())


def objects_geojson(events: list[ObjectEvent], start: datetime, end: datetime) -> dict[str, Any]:
    """The objects a camera saw in the range: each one's path inside it as a LineString (a Point when one fix)."""
    features = []
    for event in events:
        if event.last_seen < start or event.first_seen >= end:
            continue
        points = [p for p in event.trajectory if start <= p.time < end]
        coords = [[p.lon, p.lat] for p in points] or [[event.position.lon, event.position.lat]]
        geometry = (
            {"type": "LineString", "coordinates": coords}
            if len(coords) > 1
            else {
                "type": "Point",
                "coordinates": coords[0],
            }
        )
        features.append(
            {
                "type": "Feature",
                "id": event.event_id,
                "geometry": geometry,
                "properties": {
                    "object_id": event.object_id,
                    "label": event.label.value,
                    "first_seen": event.first_seen.isoformat(),
                    "last_seen": event.last_seen.isoformat(),
                    "best_score": event.best_score,
                    "times": [p.time.isoformat() for p in points],
                },
            }
        )
    return {"type": "FeatureCollection", "features": features}
