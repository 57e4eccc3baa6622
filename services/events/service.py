"""Wiring: object events from the bus -> CoT XML -> the TAK endpoint."""

from __future__ import annotations

import logging

from services.events.config import EventsSettings
from services.events.cot import event_xml
from services.events.sender import CotSender
from shared.bus import Bus, Delivery
from shared.contracts.events import ObjectEvent
from shared.contracts.topics import Filters

logger = logging.getLogger(__name__)

SERVICE = "events"


class CotBridge:
    """Sends every object event it is given as CoT; counts what went out and what failed."""

    def __init__(self, settings: EventsSettings, sender: CotSender) -> None:
        self.settings = settings
        self.sender = sender
        self.sent = 0
        self.failed = 0

    def handle(self, delivery: Delivery) -> None:
        """One object event from the bus."""
        message = delivery.message
        if not isinstance(message, ObjectEvent):
            return
        xml = event_xml(message, uid_prefix=self.settings.uid_prefix, stale_s=self.settings.stale_s)
        if self.sender.send(xml):
            self.sent += 1
        else:
            self.failed += 1


def subscribe(bridge: CotBridge, bus: Bus) -> None:
    """Follow every camera's object events (one instance per TAK endpoint: not a shared subscription)."""
    bus.subscribe(Filters.OBJECT_EVENTS, bridge.handle)
