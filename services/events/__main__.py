"""``python -m services.events``: send events, tracks, obstacles and assets to TAK as CoT until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys

from services.events.config import EventsSettings
from services.events.sender import CotSender
from services.events.service import SERVICE, CotBridge, subscribe
from shared.bus import Bus, BusSettings
from shared.runtime import configure_logging, settings_or_exit, stop_on_signals

logger = logging.getLogger("services.events")


def main() -> int:
    """Connect, serve until a signal, say offline; exit 1 on a configuration error."""
    configure_logging()
    settings = settings_or_exit("events", EventsSettings)
    bus_settings = settings_or_exit("events", BusSettings)
    stop = stop_on_signals(logger)
    sender = CotSender(settings.tak_url, multicast_ttl=settings.multicast_ttl, retry_s=settings.tcp_retry_s)
    bridge = CotBridge(settings, sender).start()
    # A clean session: what was published while the bridge was away is past, and TAK wants the present.
    with Bus(bus_settings, service=SERVICE, instance=settings.instance, persistent=False) as bus:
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


if __name__ == "__main__":
    sys.exit(main())
