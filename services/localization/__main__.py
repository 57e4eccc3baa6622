"""``python -m services.localization``: run a localization worker until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys

from services.localization.config import LocalizationSettings
from services.localization.service import SERVICE, LocalizationService, subscribe
from services.localization.surfaces import NoGround
from shared.bus import Bus, BusSettings
from shared.runtime import configure_logging, settings_or_exit, stop_on_signals

logger = logging.getLogger("services.localization")


def main() -> int:
    """Connect, work until a signal, say offline; exit 1 on a configuration error."""
    configure_logging()
    settings = settings_or_exit("localization", LocalizationSettings)
    bus_settings = settings_or_exit("localization", BusSettings)
    stop = stop_on_signals(logger)
    bus = Bus(bus_settings, service=SERVICE, instance=settings.instance)
    service = LocalizationService(settings, bus.publish)
    try:
        service.grounds.preload()
    except NoGround as exc:
        print(f"localization config error: {exc}", file=sys.stderr)
        return 1
    if settings.ground is None and not any(c.ground for c in settings.cameras.values()):
        logger.warning("no ground surface configured: every frame will be refused (set INUS_LOCALIZATION_GROUND)")
    with bus:
        subscribe(service, bus)
        logger.info("localization %s working in share group %s", settings.instance, settings.share_group)
        stop.wait()
        logger.info("localization %s stopping: %s", settings.instance, service.stats())
    return 0


if __name__ == "__main__":
    sys.exit(main())
