"""``python -m services.events``: send events, tracks, obstacles and assets to TAK as CoT until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys
import threading

from services.events.config import EventsSettings
from services.events.sender import CotSender
from services.events.service import SERVICE, CotBridge, subscribe
from shared.bus import Bus, BusSettings
from shared.bus.status import StatusReporter
from shared.runtime import run_service

logger = logging.getLogger("services.events")


def serve(settings: EventsSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Connect, send until ``stop``, say offline."""
    sender = CotSender(settings.tak_url, multicast_ttl=settings.multicast_ttl, retry_s=settings.tcp_retry_s)
    bridge = CotBridge(settings, sender).start()
    # A clean session: what was published while the bridge was away is past, and TAK wants the present.
    with (
        Bus(bus_settings, service=SERVICE, instance=settings.instance, persistent=False) as bus,
        StatusReporter(bus, bridge.staleness),
    ):
        subscribe(bridge, bus)
        logger.info(
            "events %s sending %s as CoT to %s",
            settings.instance,
            ", ".join(s.value for s in settings.sources),
            settings.tak_url,
        )
        stop.wait()
    bridge.stop()
    sender.close()
    logger.info("events %s: %d CoT messages sent, %d failed", settings.instance, bridge.sent, bridge.failed)
    return 0


def main() -> int:
    """Run the bridge; exit 1 on a configuration error."""
    return run_service("events", EventsSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
