"""The zones the lifecycle evaluates: read from the store, refreshed when changed or every few seconds."""

from __future__ import annotations

import logging
import threading
import time

from pymongo.errors import PyMongoError

from services.backend.lifecycle.rules import ZoneRule
from services.backend.store import zones
from services.backend.store.database import Db

logger = logging.getLogger(__name__)


class ZoneCache:
    """``get()`` returns the zones, reloading them after ``invalidate()`` or ``ttl_s`` (other instances' edits).

    When the store cannot be read the last good zones are kept and the next read waits ``retry_s``: each failed
    read costs the database timeout, and the ingest waits on it.
    """

    def __init__(self, db: Db, ttl_s: float = 2.0, retry_s: float = 15.0) -> None:
        self.db = db
        self.ttl_s = ttl_s
        self.retry_s = retry_s
        self._rules: list[ZoneRule] = []
        self._loaded = float("-inf")
        self._lock = threading.Lock()

    def invalidate(self) -> None:
        """Reload on the next ``get``."""
        with self._lock:
            self._loaded = float("-inf")

    def get(self) -> list[ZoneRule]:
        """The current zones (the last good ones while the store cannot be read)."""
        now = time.monotonic()
        with self._lock:
            if now - self._loaded < self.ttl_s:
                return self._rules
            try:
                self._rules = [ZoneRule.from_doc(d) for d in zones.all_zones(self.db)]
                self._loaded = now
            except PyMongoError as exc:
                logger.warning("zones cannot be read, keeping %d for %.0f s: %s", len(self._rules), self.retry_s, exc)
                self._loaded = now + self.retry_s - self.ttl_s
            return self._rules
