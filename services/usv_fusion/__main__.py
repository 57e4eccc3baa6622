"""``python -m services.usv_fusion``: run the USV fusion service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import sys
import threading

from services.usv_fusion.config import FusionSettings
from services.usv_fusion.matcher import ModelError
from services.usv_fusion.service import SERVICE, FusionService, subscribe
from shared.bus import Bus, BusSettings
from shared.bus.status import StatusReporter
from shared.runtime import run_service

logger = logging.getLogger("services.usv_fusion")


def serve(settings: FusionSettings, bus_settings: BusSettings, stop: threading.Event) -> int:
    """Load the matcher, connect, serve until ``stop``, say offline; exit 1 when the model cannot be loaded."""
    try:
        service = FusionService(settings)
    except ModelError as exc:
        print(f"usv_fusion config error: {exc}", file=sys.stderr)
        return 1
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus, StatusReporter(bus, service.staleness):
        subscribe(service, bus)
        logger.info("usv_fusion %s fusing %s with %s", settings.instance, settings.groups, service.matcher)
        stop.wait()
    logger.info("usv_fusion counters: %s", service.counters)
    return 0


def main() -> int:
    """Run the fusion service; exit 1 on a configuration or model error."""
    return run_service("usv_fusion", FusionSettings, serve)


if __name__ == "__main__":
    sys.exit(main())
