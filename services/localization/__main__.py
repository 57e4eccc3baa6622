"""``python -m services.localization``: run a localization worker until Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from types import FrameType

from pydantic import ValidationError

from services.localization.config import LocalizationSettings
from services.localization.service import SERVICE, LocalizationService, subscribe
from services.localization.surfaces import NoGround
from shared.bus import Bus, BusSettings

logger = logging.getLogger("services.localization")


def main() -> int:
    """Connect, work until a signal, say offline; exit 1 on a configuration error."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        settings = LocalizationSettings()
        bus_settings = BusSettings()
    except ValidationError as exc:
        print(f"localization config error: {exc}", file=sys.stderr)
        return 1
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        logger.info("%s received; stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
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
