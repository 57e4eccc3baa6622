"""Wiring: store, ingest (bus -> batches -> store), live-stream hub, command sweeper and the web app."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from pymongo.errors import ConnectionFailure

from services.backend.api.users.service import ensure_admin
from services.backend.app import create_app
from services.backend.batching import Batcher
from services.backend.command_watch import CommandWatch
from services.backend.config import BackendSettings
from services.backend.http.context import BackendContext
from services.backend.ingest import SUBSCRIBED, Ingest
from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings
from services.backend.lifecycle.partitions import Partitions, asset_of, partition_of
from services.backend.lifecycle.snapshots import Snapshotter
from services.backend.lifecycle.zonecache import ZoneCache
from services.backend.live.hub import StreamHub
from services.backend.metrics import Metrics, ServiceStatusCollector
from services.backend.store import assets, object_events, service_status
from services.backend.store.database import Store
from services.backend.sweeper import Periodic, apply_retention, expire_commands
from shared.bus import Bus, BusSettings
from shared.contracts.topics import Filters

logger = logging.getLogger(__name__)

SERVICE = "backend"
SHARE_GROUP = "backend"
COMMAND_SWEEP_S = 0.25
PARTITIONED = (Filters.LOCALIZED, Filters.ASSET_STATUS)
"""What the lifecycle reads: with partitions, each partition's holder consumes these over the partition's session."""
DRAIN_S = 10.0


class Backend:
    """One back-end instance: ``start()`` connects everything, ``app`` serves HTTP, ``stop()`` ends it."""

    def __init__(self, settings: BackendSettings, bus_settings: BusSettings | None = None) -> None:
        self.settings = settings
        self.metrics = Metrics()
        self.store = Store(settings)
        self.metrics.registry.register(ServiceStatusCollector(lambda: service_status.list_statuses(self.store.db)))
        self.hub = StreamHub(
            self.store.db,
            poll_s=settings.stream_poll_s,
            gap_grace_s=settings.stream_gap_grace_s,
            buffer=settings.stream_buffer,
        )
        bus_config = (bus_settings or BusSettings()).model_copy(
            update={"receive_maximum": settings.ingest_receive_maximum}
        )
        self.bus_config = bus_config
        self.bus = Bus(bus_config, service=SERVICE, instance=settings.instance)
        self.bus.on_reject = lambda kind, _reason: self.metrics.rejected.labels(kind=kind, reason="invalid").inc()
        self.zone_cache = ZoneCache(self.store.db)
        self.lifecycle = Lifecycle(
            LifecycleSettings(
                end_after_s=settings.event_end_after_s,
                update_interval_s=settings.event_update_interval_s,
                trajectory_interval_s=settings.event_trajectory_interval_s,
                trajectory_max=settings.event_trajectory_max,
                hysteresis_m=settings.alert_hysteresis_m,
                presence_memory_s=settings.alert_presence_memory_s,
                rule_max_alerts=settings.alert_rule_max,
                rule_window_s=settings.alert_rule_window_s,
                durable=settings.lifecycle_partitions > 0,
            ),
            self.zone_cache.get,
        )
        self.metrics.untracked_fixes.set_function(lambda: self.lifecycle.untracked)
        self.metrics.alerts_grouped.set_function(lambda: self.lifecycle.limiter.held)
        self.metrics.repeated_fixes.set_function(lambda: self.lifecycle.repeated)
        self.partition_buses: dict[int, Bus] = {}
        self.metrics.partitions_held.set_function(lambda: len(self.partition_buses))
        self.partitions = (
            Partitions(
                self.store.db,
                settings.instance,
                settings.lifecycle_partitions,
                settings.lifecycle_lease_s,
                self._gain,
                self._lose,
            )
            if settings.lifecycle_partitions
            else None
        )
        self.ingest = Ingest(
            self.store.db,
            self.metrics,
            history_interval_s=settings.history_interval_s,
            trajectory_interval_s=settings.trajectory_interval_s,
            lifecycle=self.lifecycle,
            publish=self.bus.publish,
            snapshotter=Snapshotter(max_frames=settings.snapshot_frames),
        )
        self.ingest.listeners.append(self.hub.wake)
        self.batcher: Batcher | None = None
        self.generated_password: str | None = None
        """The initial admin's password when this start generated it (development mode), to show once."""
        self.command_watch = CommandWatch(self.store.db, self.metrics)
        db = self.store.db
        self.housekeeping = [
            Periodic("command-timeouts", COMMAND_SWEEP_S, lambda: expire_commands(db, self.hub.wake)),
            Periodic("retention", settings.retention_interval_s, lambda: apply_retention(db, settings.retention_s)),
            Periodic("event-ends", settings.event_sweep_s, self.ingest.expire),
        ]
        self.context = BackendContext(
            settings,
            self.store,
            self.metrics,
            self.hub,
            self.bus,
            bus_problem=self._bus_problem,
            ingest_pending=lambda: len(self.batcher) if self.batcher is not None else 0,
            zones_changed=self.zone_cache.invalidate,
        )
        self.app = create_app(self.context)

    def _owned(self, k: int) -> Callable[[str | None], bool]:
        count = self.settings.lifecycle_partitions
        return lambda asset: asset is not None and partition_of(asset, count) == k

    def _gain(self, k: int) -> None:
        """Partition ``k`` is this instance's: go on with its running events from the store, then consume it."""
        owned = self._owned(k)
        saved = [state for asset, state in object_events.running_states(self.store.db) if owned(asset)]
        states = {asset: doc for asset, doc in assets.lifecycle_states(self.store.db).items() if owned(asset)}
        taken = self.lifecycle.resume(saved, states)
        logger.info("partition %d: %d running events and %d assets' states taken over", k, taken, len(states))
        assert self.batcher is not None
        bus = Bus(self.bus_config, service=SERVICE, instance=f"lifecycle-p{k}")
        for topic_filter in PARTITIONED:
            bus.subscribe_deferred(topic_filter, self.batcher.put, accept=lambda topic: owned(asset_of(topic)))
        self.partition_buses[k] = bus.start()

    def _lose(self, k: int) -> None:
        """Stop consuming partition ``k``, store what it queued, and forget its objects (the next holder's)."""
        bus = self.partition_buses.pop(k, None)
        if bus is not None:
            bus.stop()
        if self.batcher is not None and not self.batcher.drain(DRAIN_S):
            logger.warning("partition %d: its queued messages were not all stored in %.0f s", k, DRAIN_S)
        owned = self._owned(k)
        self.lifecycle.forget(owned)

    def wait_ready(self, timeout: float = 10.0) -> bool:
        """Whether the bus and every partition's consumer connected and subscribed within ``timeout``."""
        deadline = time.monotonic() + timeout
        buses = [self.bus, *self.partition_buses.values()]
        return all(b.wait_connected(max(0.0, deadline - time.monotonic())) for b in buses)

    def _bus_problem(self) -> str | None:
        if self.bus.connected:
            return None
        return self.bus.last_error or "not connected to the broker"

    def _setup_store(self) -> None:
        deadline = time.monotonic() + self.settings.startup_timeout_s
        while True:
            try:
                self.store.setup()
                return
            except ConnectionFailure as exc:
                if time.monotonic() > deadline:
                    raise
                logger.warning("database not reachable yet (%s); retrying", exc)
                time.sleep(1.0)

    def start(self) -> Backend:
        """Prepare the store (indexes, initial admin), then consume the bus and follow the stream."""
        self._setup_store()
        self.generated_password = ensure_admin(db=self.store.db, settings=self.settings)
        self.hub.start()
        self.batcher = Batcher(
            self.ingest.store,
            self.metrics,
            max_batch=self.settings.ingest_batch_max,
            wait_s=self.settings.ingest_batch_wait_ms / 1000,
            max_pending=self.settings.ingest_receive_maximum,
        )
        for topic_filter in SUBSCRIBED:
            if self.partitions is None or topic_filter not in PARTITIONED:
                self.bus.subscribe_deferred(topic_filter, self.batcher.put, share_group=SHARE_GROUP)
        self.bus.subscribe(Filters.COMMANDS, self.command_watch.handle, share_group=SHARE_GROUP)
        if self.settings.snapshot_frames:
            self.bus.subscribe_deferred(Filters.FRAMES, self.ingest.frame)
        self.bus.start()
        if self.partitions is not None:
            self.partitions.start()
        for job in self.housekeeping:
            job.start()
        return self

    def stop(self) -> None:
        """Stop consuming (unstored messages stay unacknowledged; partitions are given back once their queued
        messages are stored), then the workers, then the store."""
        if self.partitions is not None:
            self.partitions.stop()
        self.bus.stop()
        if self.batcher is not None:
            self.batcher.stop()
        for job in self.housekeeping:
            job.stop()
        self.hub.stop()
        self.context.basemaps.close()
        self.store.close()
