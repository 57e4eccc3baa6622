"""HTTP routes of recordings: a camera's segment index (a replay timeline), clips out, the objects seen.

Clips and objects files are audited (``clip_log``: who, when, which camera, range and format).
"""

from __future__ import annotations

import json

from flask import Response

from services.backend.api.recordings import service
from services.backend.api.recordings.models import ClipQuery, RangeQuery, Segment, SegmentList
from services.backend.http.auth import current
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from services.backend.store import object_events

api = Api("recordings", "recordings", "/api/v1/recordings")
CLIP_MEDIA = {"ts": "video/mp2t", "mp4": "video/mp4"}
GEOJSON = "application/geo+json"
UPSTREAM_ERRORS = (502, 504)


@api.route(
    "GET",
    "/<asset>/<camera>",
    summary="A camera's recorded segments in a time range (its replay timeline)",
    role=Role.VIEWER,
    query=RangeQuery,
    response=SegmentList,
)
def list_segments(asset: str, camera: str, query: RangeQuery) -> SegmentList:
    """Oldest first; a gap between two segments is time nothing was recorded."""
    docs = service.segments(ctx().store.db, asset, camera, query.start, query.end)
    items = [
        Segment(start=d["start"], end=d["end"], frames=d["frames"], bytes=d["bytes"], held=d.get("held") == "yes")
        for d in docs
    ]
    return SegmentList(asset=asset, camera=camera, items=items)


@api.route(
    "GET",
    "/<asset>/<camera>/clip",
    summary="A clip of a camera: MPEG-TS with its MISB ST 0601 KLV (STANAG 4609), or MP4; audited",
    role=Role.VIEWER,
    query=ClipQuery,
    media=tuple(CLIP_MEDIA.values()),
    errors=UPSTREAM_ERRORS,
)
def get_clip(asset: str, camera: str, query: ClipQuery) -> Response:
    """From the keyframe at or before ``start`` to ``end``; ``X-Clip-Start`` is its first frame's capture time."""
    context = ctx()
    data, first = service.clip(context.settings, context.store.db, asset, camera, query.start, query.end, query.format)
    service.audit(
        context.store.db,
        user=current().username,
        asset=asset,
        camera=camera,
        start=query.start,
        end=query.end,
        what=f"clip.{query.format}",
        size=len(data),
    )
    name = f"{asset}-{camera}-{first.strftime('%Y%m%dT%H%M%SZ')}.{query.format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"', "X-Clip-Start": first.isoformat()}
    return Response(data, mimetype=CLIP_MEDIA[query.format], headers=headers)


@api.route(
    "GET",
    "/<asset>/<camera>/objects",
    summary="GeoJSON of the objects a camera saw in a time range (their paths), to go with a clip; audited",
    role=Role.VIEWER,
    query=RangeQuery,
    media=(GEOJSON,),
)
def get_objects(asset: str, camera: str, query: RangeQuery) -> Response:
    """A FeatureCollection: one feature per object event, its path inside the range and its times."""
    context = ctx()
    events = object_events.seen_by(context.store.db, asset=asset, camera=camera, start=query.start, end=query.end)
    body = json.dumps(service.objects_geojson(events, query.start, query.end)).encode()
    service.audit(
        context.store.db,
        user=current().username,
        asset=asset,
        camera=camera,
        start=query.start,
        end=query.end,
        what="objects.geojson",
        size=len(body),
    )
    return Response(body, mimetype=GEOJSON)
