"""``python -m services.usv_fusion``: run the USV fusion service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys

from pydantic import ValidationError

from services.usv_fusion.config import FusionSettings
from services.usv_fusion.matcher import ModelError
from services.usv_fusion.service import SERVICE, FusionService, subscribe
from shared.bus import Bus, BusSettings
from shared.bus.status import StatusReporter
from shared.runtime import configure_logging, stop_on_signals

logger = logging.getLogger("services.usv_fusion")


def main() -> int:
    """Connect, serve until a signal, say offline; exit 1 on a configuration or model error."""
    configure_logging()
    try:
        settings = FusionSettings()
        bus_settings = BusSettings()
        service = FusionService(settings)
    except (ValidationError, ModelError) as exc:
        print(f"usv_fusion config error: {exc}", file=sys.stderr)
        return 1
    stop = stop_on_signals(logger)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus, StatusReporter(bus, service.staleness):
        subscribe(service, bus)
        logger.info("usv_fusion %s fusing %s with %s", settings.instance, settings.groups, service.matcher)
        stop.wait()
    logger.info("usv_fusion counters: %s", service.counters)
    return 0


if __name__ == "__main__":
    sys.exit(main())
