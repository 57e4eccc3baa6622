"""``python -m services.usv_fusion``: run the USV fusion service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from types import FrameType

from pydantic import ValidationError

from services.usv_fusion.config import FusionSettings
from services.usv_fusion.matcher import ModelError
from services.usv_fusion.service import SERVICE, FusionService, subscribe
from shared.bus import Bus, BusSettings

logger = logging.getLogger("services.usv_fusion")


def main() -> int:
    """Connect, serve until a signal, say offline; exit 1 on a configuration or model error."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        settings = FusionSettings()
        bus_settings = BusSettings()
        service = FusionService(settings)
    except (ValidationError, ModelError) as exc:
        print(f"usv_fusion config error: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        logger.info("%s received; stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus:
        subscribe(service, bus)
        logger.info("usv_fusion %s fusing %s with %s", settings.instance, settings.groups, service.matcher)
        stop.wait()
    logger.info("usv_fusion counters: %s", service.counters)
    return 0


if __name__ == "__main__":
    sys.exit(main())
