"""HTTP routes of the tracks domain."""

from __future__ import annotations

from flask import Response

from services.backend.api.common import not_found
from services.backend.api.tracks import service
from services.backend.api.tracks.models import TrackDetail, TrackFormatQuery, TrackPage, TrackQuery
from services.backend.http import formats
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role

api = Api("tracks", "tracks", "/api/v1/tracks")
_GEO = ("application/json", formats.GEOJSON)


@api.route("GET", "", summary="List tracks", role=Role.VIEWER, query=TrackQuery, response=TrackPage, media=_GEO)
def list_tracks(query: TrackQuery) -> TrackPage | Response:
    """JSON, or GeoJSON with each track's trajectory as a LineString."""
    context = ctx()
    items, after = service.list_tracks(db=context.store.db, query=query, window=query.window())
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        paths = service.trajectories(
            db=context.store.db, track_ids=[t.track_id for t in items], limit=service.GEOJSON_POINTS_PER_PAGE
        )
        features = [service.feature(t, paths.get(t.track_id, [])) for t in items]
        return formats.feature_collection(features, query.next_cursor(after))
    return TrackPage(items=items, next_cursor=query.next_cursor(after))


@api.route(
    "GET",
    "/<track_id>",
    summary="One track with its trajectory",
    role=Role.VIEWER,
    query=TrackFormatQuery,
    response=TrackDetail,
    media=_GEO,
)
def get_track(track_id: str, query: TrackFormatQuery) -> TrackDetail | Response:
    """JSON, or a GeoJSON Feature (LineString)."""
    context = ctx()
    track = service.get_track(db=context.store.db, track_id=track_id, max_points=context.settings.trajectory_max_points)
    if track is None:
        raise not_found("track", track_id)
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        return formats.geojson(service.feature(track, track.trajectory))
    return track
