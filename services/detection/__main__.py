"""``python -m services.detection``: run a detection worker until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys

from services.detection.config import DetectionSettings
from services.detection.service import SERVICE, DetectionService, subscribe
from shared.bus import Bus, BusSettings
from shared.runtime import configure_logging, settings_or_exit, stop_on_signals

logger = logging.getLogger("services.detection")


def main() -> int:
    """Connect, work until a signal, say offline; exit 1 on a configuration error."""
    configure_logging()
    settings = settings_or_exit("detection", DetectionSettings)
    bus_settings = settings_or_exit("detection", BusSettings)
    stop = stop_on_signals(logger)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus:
        service = DetectionService(settings, bus.publish)
        subscribe(service, bus)
        logger.info("detection %s working in share group %s", settings.instance, settings.share_group)
        service.run(stop)
        logger.info("detection %s stopping: %s", settings.instance, service.stats())
    return 0


if __name__ == "__main__":
    sys.exit(main())
