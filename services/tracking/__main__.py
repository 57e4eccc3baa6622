"""``python -m services.tracking``: run the tracking service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys

from services.tracking.config import TrackingSettings
from services.tracking.service import SERVICE, TrackingService, subscribe
from shared.bus import Bus, BusSettings
from shared.runtime import configure_logging, settings_or_exit, stop_on_signals

logger = logging.getLogger("services.tracking")


def main() -> int:
    """Connect, serve until a signal, say offline; exit 1 on a configuration error."""
    configure_logging()
    settings = settings_or_exit("tracking", TrackingSettings)
    bus_settings = settings_or_exit("tracking", BusSettings)
    stop = stop_on_signals(logger)
    service = TrackingService(settings)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus:
        subscribe(service, bus)
        logger.info("tracking %s serving %s", settings.instance, settings.cameras or "every camera of its partition")
        stop.wait()
    logger.info("tracking %s stopping: %d late detections left", settings.instance, service.late_detections)
    return 0


if __name__ == "__main__":
    sys.exit(main())
