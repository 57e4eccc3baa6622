"""``python -m services.detection``: run a detection worker until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from types import FrameType

from pydantic import ValidationError

from services.detection.config import DetectionSettings
from services.detection.service import SERVICE, DetectionService, subscribe
from shared.bus import Bus, BusSettings

logger = logging.getLogger("services.detection")


def main() -> int:
    """Connect, work until a signal, say offline; exit 1 on a configuration error."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        settings = DetectionSettings()
        bus_settings = BusSettings()
    except ValidationError as exc:
        print(f"detection config error: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        logger.info("%s received; stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus:
        service = DetectionService(settings, bus.publish)
        subscribe(service, bus)
        logger.info("detection %s working in share group %s", settings.instance, settings.share_group)
        service.run(stop)
        logger.info("detection %s stopping: %s", settings.instance, service.stats())
    return 0


if __name__ == "__main__":
    sys.exit(main())
