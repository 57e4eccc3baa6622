"""Track queries: plain functions over the store."""

from __future__ import annotations

from typing import Any

from services.backend.api.tracks.models import TrackDetail, TrackItem, TrackQuery, TrajectoryPoint
from services.backend.http import formats
from services.backend.store import tracks
from services.backend.store.database import Db
from services.backend.store.query import Window

_FIELDS = frozenset(TrackItem.model_fields)
_POINT_FIELDS = frozenset(TrajectoryPoint.model_fields)
GEOJSON_POINTS_PER_PAGE = 20_000


def _item(doc: dict[str, Any]) -> TrackItem:
    return TrackItem.model_validate({k: v for k, v in doc.items() if k in _FIELDS})


def _points(docs: list[dict[str, Any]]) -> list[TrajectoryPoint]:
    return [TrajectoryPoint.model_validate({k: v for k, v in d.items() if k in _POINT_FIELDS}) for d in docs]


def list_tracks(*, db: Db, query: TrackQuery, window: Window) -> tuple[list[TrackItem], str | None]:
    """A page of tracks and the key to continue after."""
    where = tracks.conditions(
        assets=query.asset,
        cameras=query.camera,
        labels=[v.value for v in query.label or []],
        states=[v.value for v in query.state or []],
    )
    docs, after = tracks.find_page(db, where=where, window=window, limit=query.limit)
    return [_item(d) for d in docs], after


def trajectories(*, db: Db, track_ids: list[str], limit: int) -> dict[str, list[TrajectoryPoint]]:
    """The trajectories of several tracks."""
    found = tracks.trajectory(db, track_ids=track_ids, limit=limit)
    return {track_id: _points(docs) for track_id, docs in found.items()}


def get_track(*, db: Db, track_id: str, max_points: int) -> TrackDetail | None:
    """One track with its newest ``max_points`` trajectory points."""
    doc = tracks.get(db, track_id=track_id)
    if doc is None:
        return None
    points = trajectories(db=db, track_ids=[track_id], limit=max_points)[track_id]
    return TrackDetail.model_validate({**_item(doc).model_dump(), "trajectory": points})


def feature(item: TrackItem, points: list[TrajectoryPoint]) -> dict[str, Any]:
    """A track as a GeoJSON Feature: its trajectory as a LineString, or its position as a Point."""
    geometry: dict[str, Any] | None = None
    if len(points) >= 2:
        geometry = formats.line((p.lon, p.lat, p.alt_m) for p in points)
    elif item.position is not None:
        geometry = formats.point(item.position.lon, item.position.lat, item.position.alt_m)
    return formats.feature(item.track_id, geometry, item.model_dump(mode="json"))
