"""Which segments retention removes: by age (days, longer for segments an event holds) and by disk share.

Age first: a segment that ended more than ``keep_days`` ago goes, unless an event holds it, then it goes
after ``event_keep_days``. Then size: while the camera's segments take more than its budget (its share of
the disk), the oldest go, those no event holds before those one does (the budget is a hard limit).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta

from services.ingest.recorder.files import SegmentFile

logger = logging.getLogger(__name__)

Held = Callable[[datetime, datetime], bool]


@dataclass(frozen=True, slots=True)
class RetentionRule:
    """How long and how much a camera keeps."""

    keep_days: float
    event_keep_days: float
    budget_bytes: int


def to_remove(segments: list[SegmentFile], rule: RetentionRule, now: datetime, held: Held) -> list[SegmentFile]:
    """The segments to delete now, oldest first (``segments``: the camera's closed ones)."""
    plain_limit = now - timedelta(days=rule.keep_days)
    held_limit = now - timedelta(days=rule.event_keep_days)
    gone: set[str] = set()
    kept: list[tuple[SegmentFile, bool]] = []
    for segment in segments:
        is_held = held(segment.start, segment.end)
        if segment.end < (held_limit if is_held else plain_limit):
            gone.add(segment.relative)
        else:
            kept.append((segment, is_held))
    total = sum(s.bytes for s, _ in kept)
    for want_held in (False, True):
        for segment, is_held in sorted(kept, key=lambda k: k[0].start):
            if total <= rule.budget_bytes:
                break
            if is_held == want_held and segment.relative not in gone:
                gone.add(segment.relative)
                total -= segment.bytes
    return sorted((s for s in segments if s.relative in gone), key=lambda s: s.start)
