"""``python -m services.localization``: run a localization worker until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys
import threading

from services.localization.config import LocalizationSettings
from services.localization.service import SERVICE, LocalizationService, subscribe
from services.localization.surfaces import NoGround
from shared.bus import Bus, BusSettings
from shared.bus.status import StatusReporter
from shared.runtime import run_service

logger = logging.getLogger("services.localization")


def serve(settings: LocalizationSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Load the ground surfaces, connect, work until ``stop``, say offline; 1 when a ground cannot be read."""
    bus = Bus(bus_settings, service=SERVICE, instance=settings.instance)
    service = LocalizationService(settings, bus.publish)
    try:
        service.grounds.preload()
    except NoGround as exc:
        print(f"localization config error: {exc}", file=sys.stderr)
        return 1
    if settings.ground is None and not any(c.ground for c in settings.cameras.values()):
        logger.warning("no ground surface configured: every frame will be refused (set INUS_LOCALIZATION_GROUND)")
    with bus, StatusReporter(bus, service.staleness):
        subscribe(service, bus)
        logger.info("localization %s working in share group %s", settings.instance, settings.share_group)
        stop.wait()
        logger.info("localization %s stopping: %s", settings.instance, service.stats())
    return 0


def main() -> int:
    """Run the worker; exit 1 on a configuration error."""
    return run_service("localization", LocalizationSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
