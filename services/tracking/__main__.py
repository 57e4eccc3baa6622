"""``python -m services.tracking``: run the tracking service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys
import threading

from services.tracking.config import TrackingSettings
from services.tracking.service import SERVICE, TrackingService, subscribe
from shared.bus import Bus, BusSettings
from shared.bus.status import StatusReporter
from shared.runtime import run_service

logger = logging.getLogger("services.tracking")


def serve(settings: TrackingSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Connect, serve until ``stop``, say offline."""
    service = TrackingService(settings)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus, StatusReporter(bus, service.staleness):
        subscribe(service, bus)
        logger.info("tracking %s serving %s", settings.instance, settings.cameras or "every camera of its partition")
        stop.wait()
    logger.info(
        "tracking %s stopping: %d late detections left, track commands per issuer %s",
        settings.instance,
        service.late_detections,
        dict(service.by_issuer),
    )
    return 0


def main() -> int:
    """Run the service; exit 1 on a configuration error."""
    return run_service("tracking", TrackingSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
