"""Obstacle queries: plain functions over the store."""

from __future__ import annotations

from typing import Any

from services.backend.api.obstacles.models import ObstacleItem, ObstacleQuery
from services.backend.http import formats
from services.backend.store import obstacles
from services.backend.store.database import Db
from services.backend.store.documents import to_model
from services.backend.store.query import Window


def list_obstacles(*, db: Db, query: ObstacleQuery, window: Window) -> tuple[list[ObstacleItem], str | None]:
    """A page of obstacles and the key to continue after."""
    where = obstacles.conditions(groups=query.group, min_confidence=query.min_confidence, box=query.box())
    docs, after = obstacles.find_page(db, where=where, window=window, limit=query.limit)
    return [to_model(ObstacleItem, d) for d in docs], after


def feature(item: ObstacleItem) -> dict[str, Any]:
    """An obstacle as a GeoJSON Point Feature."""
    p = item.position
    return formats.feature(item.id, formats.point(p.lon, p.lat, p.alt_m), item.model_dump(mode="json"))
