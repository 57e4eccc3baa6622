"""Wiring: object events, tracks, USV obstacles and assets from the bus -> CoT XML -> rate limit -> TAK."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from datetime import datetime

from services.events.assets import AssetBook
from services.events.config import EventsSettings, Source
from services.events.cot import Outgoing, to_xml
from services.events.objects import event_cot
from services.events.obstacle_ids import ObstacleIds
from services.events.obstacles import obstacle_cots
from services.events.sender import CotSender
from services.events.throttle import Throttle
from services.events.tracks import is_tracked, track_cot
from services.events.video import VideoLinks
from shared.bus import Bus, Delivery
from shared.contracts.assets import AssetStatus
from shared.contracts.base import utc_now
from shared.contracts.events import EventPhase, ObjectEvent
from shared.contracts.localization import LocalizedObject
from shared.contracts.telemetry import Telemetry
from shared.contracts.topics import Filters
from shared.contracts.usv import ObstacleReport
from shared.staleness import Staleness

logger = logging.getLogger(__name__)

SERVICE = "events"
FLUSH_MIN_S = 0.05
FLUSH_MAX_S = 0.5


def capture_time(message: object) -> datetime | None:
    """When what an object message tells was seen; None for what is not an object sighting (asset state, and an
    event's end, which clears the object from TAK however late it comes)."""
    if isinstance(message, ObjectEvent):
        return None if message.phase is EventPhase.END else message.last_seen
    if isinstance(message, LocalizedObject | ObstacleReport):
        return message.capture_time
    return None


class CotBridge:
    """Maps every message it is given to CoT, rate-limits per uid and sends; counts what went out and what failed."""

    def __init__(
        self,
        settings: EventsSettings,
        sender: CotSender,
        *,
        clock: Callable[[], float] = time.monotonic,
        now: Callable[[], datetime] = utc_now,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self.settings = settings
        self.sender = sender
        self.video = VideoLinks(settings.video_base_url)
        self.assets = AssetBook(settings, now)
        self.obstacle_ids = ObstacleIds(settings.obstacle_gate_m, forget_s=settings.obstacle_stale_s)
        self.throttle = Throttle(settings.min_interval_s, clock)
        self.staleness = Staleness(settings.staleness_budget_s, wall)
        self.sent = 0
        self.failed = 0
        self._count_lock = threading.Lock()
        self._stop = threading.Event()
        self._flusher: threading.Thread | None = None

    def outgoing(self, message: object) -> list[Outgoing]:
        """The CoT items one message gives (none for a source that is not sent)."""
        s = self.settings
        if isinstance(message, ObjectEvent) and s.sends(Source.EVENTS):
            return [event_cot(message, s, self.video.url(message.asset, message.camera))]
        if isinstance(message, LocalizedObject) and s.sends(Source.TRACKS) and is_tracked(message):
            return [track_cot(message, s, self.video.url(message.asset, message.camera))]
        if isinstance(message, ObstacleReport) and s.sends(Source.OBSTACLES):
            return obstacle_cots(message, s, self.obstacle_ids)
        if isinstance(message, AssetStatus):
            self.video.learn(message)
            if s.sends(Source.ASSETS):
                return self.assets.on_status(message, self.video.of_asset(message.asset))
        if isinstance(message, Telemetry) and s.sends(Source.ASSETS):
            return self.assets.on_telemetry(message, self.video.of_asset(message.asset))
        return []

    def handle(self, delivery: Delivery) -> None:
        """One message from the bus: each CoT item goes out now, or is held until its uid's interval passed; an
        object seen longer ago than the staleness budget is dropped (counted), not sent to TAK already stale."""
        seen = capture_time(delivery.message)
        if seen is not None and not self.staleness.admit(seen):
            return
        for item in self.outgoing(delivery.message):
            xml = self.throttle.offer(item.cot.uid, to_xml(item.cot), force=item.force)
            if xml is not None:
                self._send(xml)

    def flush(self) -> None:
        """Send the held messages that are due."""
        for xml in self.throttle.due():
            self._send(xml)

    def _send(self, xml: bytes) -> None:
        ok = self.sender.send(xml)
        with self._count_lock:
            if ok:
                self.sent += 1
            else:
                self.failed += 1

    def start(self) -> CotBridge:
        """Release held messages from a thread of their own (none is needed without a rate limit)."""
        if self.settings.min_interval_s > 0 and self._flusher is None:
            self._stop.clear()
            self._flusher = threading.Thread(target=self._flush_loop, name="cot-flush", daemon=True)
            self._flusher.start()
        return self

    def stop(self) -> None:
        """Stop the flusher and send what is due."""
        self._stop.set()
        if self._flusher is not None:
            self._flusher.join(timeout=5)
            self._flusher = None
        self.flush()

    def _flush_loop(self) -> None:
        period = min(FLUSH_MAX_S, max(FLUSH_MIN_S, self.settings.min_interval_s / 4))
        while not self._stop.wait(period):
            try:
                self.flush()
            except Exception:
                logger.exception("flushing held CoT failed")


def subscribe(bridge: CotBridge, bus: Bus) -> None:
    """Follow what the bridge sends (not shared: one instance per TAK endpoint); statuses always, for video links."""
    sources = bridge.settings.sources
    filters = {
        Source.EVENTS: [Filters.OBJECT_EVENTS],
        Source.TRACKS: [Filters.LOCALIZED],
        Source.OBSTACLES: [Filters.OBSTACLES],
        Source.ASSETS: [Filters.TELEMETRY],
    }
    bus.subscribe(Filters.ASSET_STATUS, bridge.handle)
    for source in sources:
        for topic_filter in filters[source]:
            bus.subscribe(topic_filter, bridge.handle)
