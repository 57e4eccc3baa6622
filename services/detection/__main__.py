"""``python -m services.detection``: run a detection worker until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys
import threading

from services.detection.config import DetectionSettings
from services.detection.service import SERVICE, DetectionService, subscribe
from shared.bus import Bus, BusSettings
from shared.bus.status import StatusReporter
from shared.runtime import run_service

logger = logging.getLogger("services.detection")


def serve(settings: DetectionSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Connect, work until ``stop``, say offline."""
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus:
        service = DetectionService(settings, bus.publish)
        subscribe(service, bus)
        logger.info("detection %s working in share group %s", settings.instance, settings.share_group)
        with StatusReporter(bus, service.staleness):
            service.run(stop)
        logger.info("detection %s stopping: %s", settings.instance, service.stats())
    return 0


def main() -> int:
    """Run the worker; exit 1 on a configuration error."""
    return run_service("detection", DetectionSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
