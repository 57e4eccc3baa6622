"""A fusion result as the platform's contract: one ObstacleReport with WGS84 positions."""

from __future__ import annotations

import hashlib
import logging
from datetime import datetime

import numpy as np

from services.usv_fusion.pipeline import FusionResult
from shared.contracts.common import GeoPosition
from shared.contracts.usv import Obstacle, ObstacleReport, ObstacleSize

logger = logging.getLogger(__name__)


def report_id(group: str, capture_time: datetime) -> str:
    """The same pair of scans always gives the same message id (idempotent storage)."""
    stamp = f"{group}|{capture_time.isoformat()}"
    return hashlib.sha256(stamp.encode()).hexdigest()[:32]


def to_report(result: FusionResult, group: str, capture_time: datetime, processing_ms: float | None) -> ObstacleReport:
    """Obstacles of ``result`` with their centres in WGS84 (ellipsoidal heights)."""
    obstacles = []
    if result.detections:
        centres = np.array([d.box.centre for d in result.detections])
        lla = result.frame.to_wgs84(centres)
        stamp = int(capture_time.timestamp() * 1000)
        for k, (det, (lat, lon, alt)) in enumerate(zip(result.detections, lla, strict=True)):
            box = det.box
            obstacles.append(
                Obstacle(
                    obstacle_id=f"{group}-{stamp}-{k}",
                    position=GeoPosition(lat=float(lat), lon=float(lon), alt_m=float(alt)),
                    size=ObstacleSize(
                        length_m=min(box.length, 500.0), width_m=min(box.width, 500.0), height_m=min(box.height, 100.0)
                    ),
                    heading_deg=None if box.heading_deg is None else float(box.heading_deg) % 360.0,
                    seen_by=list(det.seen_by),
                    confidence=float(np.clip(det.confidence, 0.0, 1.0)),
                    n_points=det.n_points,
                )
            )
    return ObstacleReport(
        id=report_id(group, capture_time),
        group=group,
        capture_time=capture_time,
        usvs=list(result.usvs),
        obstacles=obstacles,
        processing_ms=processing_ms,
    )
