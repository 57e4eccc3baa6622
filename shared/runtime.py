"""What every service's entry point does the same way: log format, settings errors, stopping on SIGINT/SIGTERM.

``run_service`` puts them together for a service on the bus."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType
from typing import TypeVar

from pydantic import ValidationError

from shared.bus import BusSettings

T = TypeVar("T")

LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def configure_logging(level: int = logging.INFO) -> None:
    """The platform's log line format on stderr."""
    logging.basicConfig(level=level, format=LOG_FORMAT)


def stop_on_signals(logger: logging.Logger) -> threading.Event:
    """An event set by the first SIGINT or SIGTERM (logged), for a service's main loop to wait on."""
    stop = threading.Event()

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        logger.info("%s received; stopping", signal.Signals(signum).name)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def settings_or_exit(name: str, load: Callable[[], T]) -> T:
    """``load()``; on a validation error (production mode refusing a default secret, say) print it and exit 1."""
    try:
        return load()
    except ValidationError as exc:
        print(f"{name} config error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None


S = TypeVar("S")


def run_service(
    name: str, load_settings: Callable[[], S], serve: Callable[[S, BusSettings, threading.Event], int]
) -> int:
    """The entry point of a bus service, the same for every one: the log format; its settings and the bus's
    (a bad one printed, exit 1); a stop event set by SIGINT or SIGTERM; then ``serve(settings, bus_settings,
    stop)``, whose return is the exit status."""
    configure_logging()
    settings = settings_or_exit(name, load_settings)
    bus_settings = settings_or_exit(name, BusSettings)
    stop = stop_on_signals(logging.getLogger(f"services.{name}"))
    return serve(settings, bus_settings, stop)
