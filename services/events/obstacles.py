"""USV obstacles (one fused report per scan pair) as CoT items: a sea-surface type, position, box size."""

from __future__ import annotations

from datetime import timedelta

from services.events.codes import HOW_MACHINE, OBSTACLE_FUNCTION, atom
from services.events.config import EventsSettings
from services.events.cot import Cot, Outgoing, height_above_ellipsoid
from services.events.obstacle_ids import ObstacleIds
from shared.contracts.usv import Obstacle, ObstacleReport

SIZE_DETAIL = "__obstacle"
"""The detail element that carries an obstacle's box (``length``, ``width``, ``height`` in m, ``heading``)."""


def obstacle_uid(prefix: str, group: str, number: int) -> str:
    """The CoT uid of an obstacle of a USV group, stable while the obstacle stays in view."""
    return f"{prefix}-obstacle-{group}-{number}"


def _size(obstacle: Obstacle) -> tuple[tuple[str, str], ...]:
    size = obstacle.size
    attributes = [
        ("length", f"{size.length_m:.2f}"),
        ("width", f"{size.width_m:.2f}"),
        ("height", f"{size.height_m:.2f}"),
        ("confidence", f"{obstacle.confidence:.2f}"),
        ("points", str(obstacle.n_points)),
        ("seen_by", ",".join(obstacle.seen_by)),
        ("source_id", obstacle.obstacle_id),
    ]
    if obstacle.heading_deg is not None:
        attributes.insert(3, ("heading", f"{obstacle.heading_deg:.1f}"))
    return tuple(attributes)


def obstacle_cots(report: ObstacleReport, settings: EventsSettings, ids: ObstacleIds) -> list[Outgoing]:
    """Every obstacle of one report; the box size travels in the ``__obstacle`` detail and the remarks."""
    numbers = ids.assign(report.group, report.capture_time, list(report.obstacles))
    stale = report.capture_time + timedelta(seconds=settings.obstacle_stale_s)
    out = []
    for obstacle, number in zip(report.obstacles, numbers, strict=True):
        size = obstacle.size
        cot = Cot(
            uid=obstacle_uid(settings.uid_prefix, report.group, number),
            type=atom(settings.affiliation, OBSTACLE_FUNCTION),
            how=HOW_MACHINE,
            time=report.timestamp,
            start=report.capture_time,
            stale=stale,
            lat=obstacle.position.lat,
            lon=obstacle.position.lon,
            hae=height_above_ellipsoid(obstacle.position),
            ce=None,
            le=None,
            callsign=f"obstacle {report.group}-{number}",
            remarks=(
                f"USV obstacle {size.length_m:.1f} x {size.width_m:.1f} x {size.height_m:.1f} m, confidence "
                f"{obstacle.confidence:.2f}, seen by {', '.join(obstacle.seen_by)}"
            ),
            extra=((SIZE_DETAIL, _size(obstacle)),),
        )
        out.append(Outgoing(cot))
    return out
