"""What every service's entry point does the same way: log format, settings errors, stopping on SIGINT/SIGTERM."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType
from typing import TypeVar

from pydantic import ValidationError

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
