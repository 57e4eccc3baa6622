"""HTTP routes of the obstacles domain."""

from __future__ import annotations

from flask import Response

from services.backend.api.obstacles import service
from services.backend.api.obstacles.models import ObstaclePage, ObstacleQuery
from services.backend.http import formats
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role

api = Api("obstacles", "obstacles", "/api/v1/obstacles")


@api.route(
    "GET",
    "",
    summary="List USV obstacles",
    role=Role.VIEWER,
    query=ObstacleQuery,
    response=ObstaclePage,
    media=("application/json", formats.GEOJSON),
)
def list_obstacles(query: ObstacleQuery) -> ObstaclePage | Response:
    """JSON or GeoJSON."""
    items, after = service.list_obstacles(db=ctx().store.db, query=query, window=query.window())
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        return formats.feature_collection([service.feature(o) for o in items], query.next_cursor(after))
    return ObstaclePage(items=items, next_cursor=query.next_cursor(after))
