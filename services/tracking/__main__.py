"""``python -m services.tracking``: run the tracking service until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from types import FrameType

from pydantic import ValidationError

from services.tracking.config import TrackingSettings
from services.tracking.service import SERVICE, TrackingService, subscribe
from shared.bus import Bus, BusSettings

logger = logging.getLogger("services.tracking")


def main() -> int:
    """Connect, serve until a signal, say offline; exit 1 on a configuration error."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        settings = TrackingSettings()
        bus_settings = BusSettings()
    except ValidationError as exc:
        print(f"tracking config error: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        logger.info("%s received; stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    service = TrackingService(settings)
    with Bus(bus_settings, service=SERVICE, instance=settings.instance) as bus:
        subscribe(service, bus)
        logger.info("tracking %s serving %s", settings.instance, settings.cameras or "every camera of its partition")
        stop.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
