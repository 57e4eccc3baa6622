"""Periodic housekeeping: commands without acknowledgement time out; documents past retention are deleted."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping

from pymongo.errors import PyMongoError

from services.backend.store import commands
from services.backend.store.database import Db
from services.backend.store.schema import purge
from shared.contracts.base import utc_now

logger = logging.getLogger(__name__)


class Periodic:
    """Runs ``task`` every ``interval_s`` in a daemon thread; a database error is logged and tried next time."""

    def __init__(self, name: str, interval_s: float, task: Callable[[], object]) -> None:
        self.name = name
        self.interval_s = interval_s
        self.task = task
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"backend-{name}", daemon=True)

    def start(self) -> None:
        """Start running."""
        self._thread.start()

    def stop(self) -> None:
        """Stop running."""
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join(5)

    def _run(self) -> None:
        while not self._stopping.wait(self.interval_s):
            try:
                self.task()
            except PyMongoError as exc:
                logger.warning("%s failed: %s", self.name, exc)


def expire_commands(db: Db, on_change: Callable[[], None]) -> list[str]:
    """Time out overdue pending commands; ``on_change`` runs when any did."""
    expired = commands.expire_overdue(db, now=utc_now())
    if expired:
        logger.info("commands timed out: %s", expired)
        on_change()
    return expired


def apply_retention(db: Db, retention_s: Mapping[str, int]) -> dict[str, int]:
    """Delete documents older than their collection's retention."""
    deleted = purge(db, retention_s, utc_now())
    if any(deleted.values()):
        logger.info("retention deleted %s", {k: v for k, v in deleted.items() if v})
    return deleted
