"""Request and response models of the obstacles domain."""

from __future__ import annotations

from typing import Literal

from pydantic import AwareDatetime, Field

from services.backend.api.common import BoxQuery, ListQuery, Name, StrictModel
from shared.contracts.common import GeoPosition
from shared.contracts.usv import ObstacleSize


class ObstacleItem(StrictModel):
    """One obstacle of one fused report."""

    id: str = Field(title="report id:obstacle id")
    report_id: str = Field(title="Obstacle report (message) id")
    group: str = Field(title="USV pair (group)")
    usvs: list[str] = Field(title="USVs whose scans were fused")
    capture_time: AwareDatetime = Field(title="Capture time of the scans")
    obstacle_id: str = Field(title="Obstacle id")
    position: GeoPosition = Field(title="Centre (WGS84)")
    size: ObstacleSize = Field(title="Box size")
    heading_deg: float | None = Field(default=None, title="Box heading from true north (deg)")
    seen_by: list[str] = Field(title="USVs whose scans contain it")
    confidence: float = Field(title="Confidence")
    n_points: int = Field(title="Points in the fused cluster")


class ObstacleQuery(ListQuery, BoxQuery):
    """Filters of the obstacle list."""

    group: list[Name] | None = Field(default=None, title="USV groups")
    min_confidence: float | None = Field(default=None, ge=0, le=1, title="Lowest confidence")
    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class ObstaclePage(StrictModel):
    """A page of obstacles."""

    items: list[ObstacleItem] = Field(title="Obstacles")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")
