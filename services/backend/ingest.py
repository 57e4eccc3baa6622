"""Bus consumer: every stored topic kind turned into idempotent writes, a batch at a time, before the ack."""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from datetime import datetime
from typing import Any

from pymongo.errors import ConnectionFailure, PyMongoError

from services.backend.lifecycle.engine import Lifecycle, Outcome
from services.backend.lifecycle.snapshots import Snapshotter
from services.backend.metrics import Metrics
from services.backend.store import (
    alerts,
    assets,
    commands,
    deadletters,
    fixes,
    object_events,
    obstacles,
    recordings,
    service_status,
    snapshots,
    tracks,
)
from services.backend.store.database import Db
from services.backend.store.downsample import Downsampler
from services.backend.store.sequence import allocate
from services.backend.store.writes import Writes, apply
from shared.bus import Delivery, TransientError
from shared.contracts import topics
from shared.contracts.base import Message, utc_now
from shared.contracts.localization import FixSource
from shared.contracts.topics import Filters, TopicKind

logger = logging.getLogger(__name__)

SUBSCRIBED = (
    Filters.SERVICE_AVAILABILITY,
    Filters.SERVICE_STATUS,
    Filters.ASSET_STATUS,
    Filters.TELEMETRY,
    Filters.DETECTIONS,
    Filters.TRACKS,
    Filters.LOCALIZED,
    Filters.COMMAND_ACKS,
    Filters.OBSTACLES,
    Filters.DEAD_LETTER,
    Filters.RECORDINGS,
)
"""Every topic except raw frames and LiDAR scans (and the commands, events and alerts the back end itself sends)."""
ALERT_SERVICE = "backend"
OBSERVED_IDS = 20_000
"""Ids of the latest fixes the lifecycle absorbed: a batch retried while the database is down, or a message the
broker delivers again, is not counted twice in its event."""
Publish = Callable[[str, Message], object]


class Ingest:
    """Builds the writes of each message and stores a batch of them in one go."""

    def __init__(
        self,
        db: Db,
        metrics: Metrics,
        *,
        history_interval_s: float,
        trajectory_interval_s: float,
        lifecycle: Lifecycle | None = None,
        publish: Publish | None = None,
        snapshotter: Snapshotter | None = None,
    ) -> None:
        self.db = db
        self.lifecycle = lifecycle
        self.snapshotter = snapshotter
        self.publish = publish
        self._write_lock = threading.Lock()
        self.metrics = metrics
        self.history_interval_s = history_interval_s
        self.trajectory_interval_s = trajectory_interval_s
        self.telemetry_sampler = Downsampler()
        self.track_sampler = Downsampler()
        self.observed = Downsampler(OBSERVED_IDS)
        self.listeners: list[Callable[[], None]] = []
        self._builders: dict[TopicKind, Callable[[Any, datetime], Writes]] = {
            TopicKind.SERVICE_AVAILABILITY: assets.service_writes,
            TopicKind.SERVICE_STATUS: service_status.status_writes,
            TopicKind.ASSET_STATUS: self._asset_status,
            TopicKind.TELEMETRY: self._telemetry,
            TopicKind.DETECTIONS: fixes.detections_writes,
            TopicKind.TRACKS: tracks.update_writes,
            TopicKind.LOCALIZED: self._localized,
            TopicKind.COMMAND_ACK: commands.ack_writes,
            TopicKind.OBSTACLES: obstacles.report_writes,
            TopicKind.DEAD_LETTER: self._dead_letter,
            TopicKind.RECORDINGS: recordings.segment_writes,
        }

    def _telemetry(self, message: Any, now: datetime) -> Writes:
        return assets.telemetry_writes(message, now, self.telemetry_sampler, self.history_interval_s)

    def _asset_status(self, message: Any, now: datetime) -> Writes:
        if self.lifecycle is not None:
            self.lifecycle.asset_status(message)
        return assets.status_writes(message, now)

    def _localized(self, message: Any, now: datetime) -> Writes:
        if self.lifecycle is not None and self.observed.admit(message.id, 0):
            self.lifecycle.observe(message)
        writes = fixes.localized_writes(message, now)
        if message.source is FixSource.TRACK:
            # speed and heading as localization gave them: where it gave none, its estimate was too uncertain
            writes.extend(tracks.fix_writes(message, now, self.track_sampler, self.trajectory_interval_s))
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
        with self._write_lock:
            self._store(deliveries)

    def expire(self) -> None:
        """End the object events unseen for too long: store and publish their end."""
        if self.lifecycle is None:
            return
        with self._write_lock:
            self.lifecycle.expire()
            outcome = self.lifecycle.take()
            if not outcome:
                return
            writes = lifecycle_writes(outcome, utc_now())
            try:
                self._apply(writes)
            except PyMongoError:
                self.lifecycle.restore(outcome)
                raise
            self._announce(outcome)
        for notify in self.listeners:
            notify()

    def frame(self, delivery: Delivery, ack: Callable[[], None]) -> None:
        """A frame for snapshots: kept briefly; the best fixes waiting for it are cut and stored."""
        ack()
        if self.snapshotter is None or not isinstance(delivery.data, bytes):
            return
        shots = self.snapshotter.frame(delivery.message, delivery.data)  # type: ignore[arg-type]
        if not shots:
            return
        try:
            snapshots.store(self.db, shots, utc_now())
        except PyMongoError as exc:
            logger.warning("%d snapshots not stored: %s", len(shots), exc)

    def _apply(self, writes: Writes) -> None:
        if writes.streamed:
            writes.number(allocate(self.db, len(writes.streamed)))
        apply(self.db, writes)

    def _announce(self, outcome: Outcome | None) -> None:
        """Publish what was stored: event lifecycle messages and alerts."""
        if outcome is None or self.lifecycle is None:
            return
        self.lifecycle.committed(outcome)
        if self.publish is None:
            return
        for event in outcome.published:
            self.publish(topics.object_events(event.asset, event.camera), event)
        for alert in outcome.alerts:
            self.publish(topics.alerts(ALERT_SERVICE), alert)

    def _store(self, deliveries: list[Delivery]) -> None:
        now = utc_now()
        writes, failed = self.build(deliveries, now)
        for delivery in failed:
            self.metrics.rejected.labels(kind=delivery.parsed.kind.value, reason="unstorable").inc()
        outcome = self.lifecycle.take() if self.lifecycle is not None else None
        if outcome:
            writes.extend(lifecycle_writes(outcome, now))
            if self.snapshotter is not None and outcome.best:
                writes.extend(snapshots.snapshot_writes(self.snapshotter.want(outcome.best), now))
        try:
            self._apply(writes)
        except ConnectionFailure as exc:
            if outcome:
                self.lifecycle.restore(outcome)  # type: ignore[union-attr]
            raise TransientError(f"database unreachable: {exc}") from exc
        except PyMongoError:
            if len(deliveries) > 1:
                if outcome:
                    self.lifecycle.restore(outcome)  # type: ignore[union-attr]
                logger.exception("batch of %d refused by the database; storing one by one", len(deliveries))
                for delivery in deliveries:
                    self._store([delivery])
                return
            logger.exception("database refused %s message %s", deliveries[0].parsed.kind, deliveries[0].message.id)
            self.metrics.rejected.labels(kind=deliveries[0].parsed.kind.value, reason="store_error").inc()
            return
        self._announce(outcome)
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


def lifecycle_writes(outcome: Outcome, now: datetime) -> Writes:
    """The writes of a lifecycle outcome: each event's newest state (with the whole state a durable lifecycle
    keeps for another instance), each alert raised."""
    writes = Writes()
    for alert in outcome.alerts:  # before the events: the stays that say "alerted" are written after the alerts
        writes.extend(alerts.raised_writes(alert, now))
    for event in outcome.stored.values():
        writes.extend(object_events.event_writes(event, now, outcome.saved.get(event.event_id)))
    for asset, state in outcome.asset_states.items():
        writes.extend(assets.lifecycle_state_writes(asset, state))
    return writes
