"""USV obstacles: one document per obstacle per fused report."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from services.backend.store.database import Db
from services.backend.store.keys import sort_key
from services.backend.store.query import Box, Window, at_least, inside, one_of, page
from services.backend.store.writes import Writes
from shared.contracts.usv import ObstacleReport

OBSTACLES = "obstacles"


def report_writes(message: ObstacleReport, now: datetime) -> Writes:
    """Each obstacle of a report is appended to the ``obstacles`` channel."""
    writes = Writes()
    for obstacle in message.obstacles:
        ident = f"{message.id}:{obstacle.obstacle_id}"
        doc = obstacle.model_dump(mode="python")
        doc.update(
            {
                "_id": ident,
                "report_id": message.id,
                "group": message.group,
                "usvs": list(message.usvs),
                "capture_time": message.capture_time,
                "sk": sort_key(message.capture_time, ident),
                "stored_at": now,
            }
        )
        writes.streamed.append((OBSTACLES, doc))
    return writes


def conditions(
    *, groups: list[str] | None = None, min_confidence: float | None = None, box: Box | None = None
) -> dict[str, Any]:
    """The filter of an obstacle query."""
    return {**one_of("group", groups), **at_least("confidence", min_confidence), **inside(box)}


def find_page(db: Db, *, where: dict[str, Any], window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """A page of obstacles."""
    return page(db[OBSTACLES], where, window, limit)
