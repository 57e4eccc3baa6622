"""Bus consumer: every stored topic kind turned into idempotent writes, a batch at a time, before the ack."""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable
from datetime import datetime
from typing import Any

from pymongo.errors import ConnectionFailure, PyMongoError

from services.backend.metrics import Metrics
from services.backend.motion import MotionTracker
from services.backend.store import assets, commands, deadletters, events, obstacles, tracks
from services.backend.store.database import Db
from services.backend.store.downsample import Downsampler
from services.backend.store.sequence import allocate
from services.backend.store.writes import Writes, apply
from shared.bus import Delivery, TransientError
from shared.contracts.base import utc_now
from shared.contracts.localization import FixSource
from shared.contracts.topics import Filters, TopicKind

logger = logging.getLogger(__name__)

SUBSCRIBED = (
    Filters.SERVICE_AVAILABILITY,
    Filters.ASSET_STATUS,
    Filters.TELEMETRY,
    Filters.DETECTIONS,
    Filters.TRACKS,
    Filters.LOCALIZED,
    Filters.COMMAND_ACKS,
    Filters.OBSTACLES,
    Filters.DEAD_LETTER,
)
"""Every topic except raw frames and LiDAR scans (and the commands the back end itself sends)."""


class Ingest:
    """Builds the writes of each message and stores a batch of them in one go."""

    def __init__(self, db: Db, metrics: Metrics, *, history_interval_s: float, trajectory_interval_s: float) -> None:
        self.db = db
        self.metrics = metrics
        self.history_interval_s = history_interval_s
        self.trajectory_interval_s = trajectory_interval_s
        self.telemetry_sampler = Downsampler()
        self.track_sampler = Downsampler()
        self.motion = MotionTracker()
        self.listeners: list[Callable[[], None]] = []
        self._builders: dict[TopicKind, Callable[[Any, datetime], Writes]] = {
            TopicKind.SERVICE_AVAILABILITY: assets.service_writes,
            TopicKind.ASSET_STATUS: assets.status_writes,
            TopicKind.TELEMETRY: self._telemetry,
            TopicKind.DETECTIONS: events.detections_writes,
            TopicKind.TRACKS: tracks.update_writes,
            TopicKind.LOCALIZED: self._localized,
            TopicKind.COMMAND_ACK: commands.ack_writes,
            TopicKind.OBSTACLES: obstacles.report_writes,
            TopicKind.DEAD_LETTER: self._dead_letter,
        }

    def _telemetry(self, message: Any, now: datetime) -> Writes:
        return assets.telemetry_writes(message, now, self.telemetry_sampler, self.history_interval_s)

    def _localized(self, message: Any, now: datetime) -> Writes:
        writes = events.localized_writes(message, now)
        if message.source is FixSource.TRACK:
            fix = (message.capture_time, message.position.lat, message.position.lon)
            motion = self.motion.observe(message.object_id, fix, (message.speed_mps, message.heading_deg))
            writes.extend(tracks.fix_writes(message, now, motion, self.track_sampler, self.trajectory_interval_s))
        return writes

    def _dead_letter(self, message: Any, now: datetime) -> Writes:
        self.metrics.dead_letters.labels(service=message.service).inc()
        return deadletters.writes(message, now)

    def build(self, deliveries: list[Delivery], now: datetime) -> tuple[Writes, list[Delivery]]:
        """The writes of every delivery it knows how to store, and those it could not build."""
        writes = Writes()
        failed: list[Delivery] = []
        for delivery in deliveries:
            builder = self._builders.get(delivery.parsed.kind)
            if builder is None:
                continue
            try:
                writes.extend(builder(delivery.message, now))
            except (ValueError, TypeError, KeyError, AttributeError):
                logger.exception("cannot store %s message %s", delivery.parsed.kind, delivery.message.id)
                failed.append(delivery)
        return writes, failed

    def store(self, deliveries: list[Delivery]) -> None:
        """Write a batch; raises :class:`TransientError` when the database cannot be reached."""
        now = utc_now()
        writes, failed = self.build(deliveries, now)
        for delivery in failed:
            self.metrics.rejected.labels(kind=delivery.parsed.kind.value, reason="unstorable").inc()
        try:
            if writes.streamed:
                writes.number(allocate(self.db, len(writes.streamed)))
            apply(self.db, writes)
        except ConnectionFailure as exc:
            raise TransientError(f"database unreachable: {exc}") from exc
        except PyMongoError:
            if len(deliveries) > 1:
                logger.exception("batch of %d refused by the database; storing one by one", len(deliveries))
                for delivery in deliveries:
                    self.store([delivery])
                return
            logger.exception("database refused %s message %s", deliveries[0].parsed.kind, deliveries[0].message.id)
            self.metrics.rejected.labels(kind=deliveries[0].parsed.kind.value, reason="store_error").inc()
            return
        self._account(deliveries, failed)

    def _account(self, deliveries: list[Delivery], failed: list[Delivery]) -> None:
        kinds = Counter(d.parsed.kind.value for d in deliveries if d not in failed)
        for kind, n in kinds.items():
            self.metrics.ingested.labels(kind=kind).inc(n)
        wall = time.time()
        for delivery in deliveries:
            self.metrics.lag.observe(max(0.0, wall - delivery.message.timestamp.timestamp()))
        self.metrics.batch_size.observe(len(deliveries))
        for notify in self.listeners:
            notify()
