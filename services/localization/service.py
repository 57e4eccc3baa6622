"""Wiring of the localization service: detections and track updates in (shared subscription), localized
objects out, one per box, on the camera's ``localized`` topic.

- A frame without a usable pose (MISSING, STALE) is not the sender's error: it is counted, logged at debug
  level, and gives nothing.
- Boxes whose ray misses the ground (above the horizon, beyond the range limit, off the height grid) are
  counted per reason and give nothing; the frame's other boxes are still localized.
- A frame that cannot be localized without guessing (no interior orientation, an MSL altitude without a
  geoid undulation, no ground surface...) is dead-lettered with the reason.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from services.localization.cameras import CameraModels, UnknownCamera
from services.localization.config import LocalizationSettings
from services.localization.fixes import FixBuilder, Outcome
from services.localization.motion_state import MotionTracker
from services.localization.poses import UnusablePose
from services.localization.surfaces import Grounds, NoGround
from shared.bus import Bus, Delivery
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.deadletter import DeadLetter
from shared.contracts.detections import Detections
from shared.contracts.localization import LocalizedObject
from shared.contracts.tracks import TrackUpdate
from shared.staleness import Staleness

logger = logging.getLogger(__name__)

SERVICE = "localization"
Publish = Callable[[str, Message], Any]
REFUSALS = (UnknownCamera, UnusablePose, NoGround)


class LocalizationService:
    """Localizes each input message and publishes the results."""

    def __init__(
        self,
        settings: LocalizationSettings,
        publish: Publish,
        *,
        clock: Callable[[], float] = time.monotonic,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self.settings = settings
        self._publish = publish
        self.grounds = Grounds(settings)
        self.motion = MotionTracker(settings.motion, clock)
        self.fixes = FixBuilder(settings, CameraModels(settings), self.grounds, self.motion)
        self._lock = threading.Lock()
        self.counters: Counter[str] = Counter()
        self.staleness = Staleness(settings.staleness_budget_s, wall)

    def handle(self, topic: str, message: Message) -> list[LocalizedObject]:
        """Localize one input message, publish its objects (or its dead letter) and return the objects; a
        message captured longer ago than the staleness budget is counted and gives nothing."""
        with self._lock:
            self.counters["received"] += 1
            frame = getattr(message, "frame", None)
            if frame is not None and not self.staleness.admit(frame.capture_time):
                self.counters["dropped_stale"] += 1
                return []
            try:
                outcome = self._outcome(message)
            except REFUSALS as exc:
                self.counters["dead_lettered"] += 1
                logger.warning("%s: refused %s: %s", SERVICE, topic, exc)
                self._publish(topics.dead_letter(SERVICE), _dead_letter(topic, message, str(exc)))
                return []
            self._count(topic, outcome)
        for obj in outcome.objects:
            self._publish(topics.localized(obj.asset, obj.camera), obj)
        return outcome.objects

    def on_delivery(self, delivery: Delivery) -> None:
        """Bus handler of both subscriptions."""
        self.handle(delivery.topic, delivery.message)

    def _outcome(self, message: Message) -> Outcome:
        if isinstance(message, Detections):
            return self.fixes.from_detections(message)
        if isinstance(message, TrackUpdate):
            return self.fixes.from_track(message)
        raise TypeError(f"localization takes detections and track updates, not {type(message).__name__}")

    def _count(self, topic: str, outcome: Outcome) -> None:
        if outcome.no_pose:
            self.counters["no_pose"] += 1
            logger.debug("%s: no usable pose, nothing localized", topic)
        for reason, n in outcome.refused.items():
            self.counters[f"refused_{reason}"] += n
        if outcome.refused:
            logger.debug("%s: refused %s", topic, dict(outcome.refused))
        self.counters["published"] += len(outcome.objects)

    def stats(self) -> dict[str, int]:
        """Counters since start, with the motion state's."""
        with self._lock:
            return {**self.counters, **{f"motion_{k}": v for k, v in self.motion.counters.items()}}


def _dead_letter(topic: str, message: Message, reason: str) -> DeadLetter:
    return DeadLetter.of(SERVICE, topic, message.to_json(), reason)


def subscribe(service: LocalizationService, bus: Bus) -> None:
    """Subscribe to every camera's detections and track updates, shared with the group's other workers."""
    group = service.settings.share_group
    detections = topics.Filters.TRACKED if service.settings.detections_from == "tracked" else topics.Filters.DETECTIONS
    bus.subscribe(detections, service.on_delivery, share_group=group)
    bus.subscribe(topics.Filters.TRACKS, service.on_delivery, share_group=group)
