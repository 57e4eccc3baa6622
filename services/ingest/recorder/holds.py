"""Time ranges of a camera held for the event retention: where object events were seen, with a margin.

The recorder learns them from the public object-event topic (``inus/v1/events/{asset}/{camera}``), which the
back end publishes for every tracked object (new, updates, end): each event holds ``[first_seen - margin,
last_seen + margin]``. Ranges are merged, kept in ``holds.json`` in the camera's folder (so a restart keeps
them) and forgotten once older than the event retention.
"""

from __future__ import annotations

import json
import logging
import threading
from datetime import datetime, timedelta
from pathlib import Path

logger = logging.getLogger(__name__)

HOLDS_FILE = "holds.json"


class EventHolds:
    """Merged held ranges of one camera (any thread adds; the recorder's thread saves and asks)."""

    def __init__(self, folder: Path, margin_s: float) -> None:
        self.file = folder / HOLDS_FILE
        self.margin = timedelta(seconds=margin_s)
        self._lock = threading.Lock()
        self._ranges: list[tuple[datetime, datetime]] = []
        self._dirty = False

    def load(self) -> None:
        """Read the saved ranges (an unreadable file is logged and starts empty)."""
        try:
            rows = json.loads(self.file.read_text(encoding="utf-8"))
            ranges = [(datetime.fromisoformat(a), datetime.fromisoformat(b)) for a, b in rows]
        except FileNotFoundError:
            return
        except (OSError, ValueError, TypeError) as exc:
            logger.warning("%s unreadable, event holds start empty: %s", self.file, exc)
            return
        with self._lock:
            for start, end in ranges:
                self._merge(start, end)

    def hold(self, first_seen: datetime, last_seen: datetime) -> None:
        """Hold what an event saw, with the margin either side."""
        with self._lock:
            self._merge(first_seen - self.margin, last_seen + self.margin)
            self._dirty = True

    def _merge(self, start: datetime, end: datetime) -> None:
        kept: list[tuple[datetime, datetime]] = []
        for a, b in self._ranges:
            if b < start or a > end:
                kept.append((a, b))
            else:
                start, end = min(a, start), max(b, end)
        kept.append((start, end))
        kept.sort()
        self._ranges = kept

    def held(self, start: datetime, end: datetime) -> bool:
        """Whether ``[start, end]`` overlaps a held range."""
        with self._lock:
            return any(a <= end and b >= start for a, b in self._ranges)

    def ranges(self) -> list[tuple[datetime, datetime]]:
        """The held ranges, oldest first."""
        with self._lock:
            return list(self._ranges)

    def forget_before(self, t: datetime) -> None:
        """Drop the ranges that ended before ``t``."""
        with self._lock:
            kept = [(a, b) for a, b in self._ranges if b >= t]
            if len(kept) != len(self._ranges):
                self._ranges, self._dirty = kept, True

    def save(self) -> None:
        """Write the ranges when they changed; raises OSError (the caller reports it)."""
        with self._lock:
            if not self._dirty:
                return
            rows = [[a.isoformat(), b.isoformat()] for a, b in self._ranges]
            self._dirty = False
        self.file.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.file.with_suffix(".tmp")
        tmp.write_text(json.dumps(rows), encoding="utf-8")
        tmp.replace(self.file)
