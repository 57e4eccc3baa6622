"""The lifecycle partitioned by asset: each instance holds a fair share of the partitions' leases.

Partition ``k`` owns the assets whose CRC-32 modulo the partition count is ``k``. Its holder consumes the
partition's lifecycle topics in order over one MQTT session that belongs to the partition, not to the
instance (see ``docs/scaling.md``); ``gain(k)`` and ``lose(k)`` start and stop that consumer. Every
``ttl_s / 3`` the instance renews its heartbeat and leases, takes free or expired partitions up to
``ceil(partitions / live instances)`` and gives back those beyond it, so a new instance gets its share and a
dead one's partitions pass to the others once its leases expire. An instance that cannot renew for two
thirds of the lease stops its partitions' consumers before anyone may take them over.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import zlib
from collections.abc import Callable

from pymongo.errors import PyMongoError

from services.backend.store import leases
from services.backend.store.database import Db
from shared.contracts import topics

logger = logging.getLogger(__name__)


def partition_of(asset: str, partitions: int) -> int:
    """The partition that owns ``asset``."""
    return zlib.crc32(asset.encode()) % partitions


def asset_of(topic: str) -> str | None:
    """The asset a topic concerns (None for a topic of no asset)."""
    try:
        return topics.parse(topic).asset
    except topics.TopicError:
        return None


class Partitions:
    """Takes, renews and gives back this instance's partitions; ``gain`` / ``lose`` run on its thread."""

    def __init__(
        self,
        db: Db,
        member: str,
        count: int,
        ttl_s: float,
        gain: Callable[[int], None],
        lose: Callable[[int], None],
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.db = db
        self.member = member
        self.count = count
        self.ttl_s = ttl_s
        self.gain = gain
        self.lose = lose
        self.clock = clock
        self.held: set[int] = set()
        self._renewed = time.monotonic()
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="backend-partitions", daemon=True)

    def start(self) -> Partitions:
        """Take this instance's share at once (when the database answers), then keep it on a thread."""
        try:
            self.tick()
        except PyMongoError as exc:
            logger.warning("partitions not taken yet: %s", exc)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Give every partition back and leave (the others take them over without waiting for the leases)."""
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join(self.ttl_s)
        with self._lock:
            for k in sorted(self.held):
                self._give_back(k)
            try:
                leases.leave(self.db, self.member)
            except PyMongoError as exc:
                logger.warning("could not leave the partition group: %s", exc)

    def _run(self) -> None:
        while not self._stopping.wait(self.ttl_s / 3):
            try:
                self.tick()
            except PyMongoError as exc:
                logger.warning("partition leases not renewed: %s", exc)
                self._fence()
            except Exception:  # the thread must go on: a partition nobody renews passes to another instance
                logger.exception("partition round failed")
                self._fence()

    def _fence(self) -> None:
        """Unrenewed for two thirds of the lease: stop consuming before another instance may take over."""
        if time.monotonic() - self._renewed < self.ttl_s * 2 / 3:
            return
        with self._lock:
            for k in sorted(self.held):
                logger.warning("partition %d: lease not renewed in time; stopping its consumer", k)
                self.lose(k)
            self.held.clear()

    def tick(self) -> None:
        """One round: heartbeat, renew, give back beyond the fair share, take up to it."""
        with self._lock:
            now = self.clock()
            leases.heartbeat(self.db, self.member, now, self.ttl_s)
            for k in sorted(self.held):
                if not leases.renew(self.db, k, self.member, now, self.ttl_s):
                    logger.warning("partition %d: lease taken by another instance", k)
                    self.held.discard(k)
                    self.lose(k)
            self._renewed = time.monotonic()
            live = leases.members(self.db, now)
            share = math.ceil(self.count / max(1, len(live)))
            for k in sorted(self.held, reverse=True)[: max(0, len(self.held) - share)]:
                self._give_back(k)
            for k in sorted(range(self.count), key=lambda p: zlib.crc32(f"{self.member}/{p}".encode())):
                if len(self.held) >= share:
                    break
                if k not in self.held and leases.claim(self.db, k, self.member, now, self.ttl_s):
                    self._take(k)

    def _take(self, k: int) -> None:
        try:
            self.gain(k)
        except Exception:
            leases.release(self.db, k, self.member)
            raise
        self.held.add(k)
        logger.info("partition %d of %d taken by %s", k, self.count, self.member)

    def _give_back(self, k: int) -> None:
        self.lose(k)
        self.held.discard(k)
        try:
            leases.release(self.db, k, self.member)
        except PyMongoError as exc:
            logger.warning("partition %d: lease not released (it expires): %s", k, exc)
        logger.info("partition %d given back by %s", k, self.member)
