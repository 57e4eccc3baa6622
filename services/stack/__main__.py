"""``python -m services.stack [--config FILE]``: run the local stack until Ctrl-C or SIGTERM."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from pathlib import Path
from types import FrameType

from pydantic import ValidationError

from services.stack.config import load_settings
from services.stack.logs import PrefixedPrinter, PrinterHandler
from services.stack.servers import ServerUnavailable
from services.stack.stack import Stack
from services.stack.supervisor import ChildFailed

logger = logging.getLogger("services.stack")


def main(argv: list[str] | None = None) -> int:
    """Start, supervise until a signal, shut down; exit 0 on a clean stop, 1 when it cannot start."""
    parser = argparse.ArgumentParser(prog="python -m services.stack", description=__doc__)
    parser.add_argument("--config", type=Path, help="YAML or JSON file with StackSettings fields")
    parser.add_argument("--only", help="comma-separated child names to start (default: all)")
    args = parser.parse_args(argv)
    try:
        settings = load_settings(args.config)
    except (ValidationError, ValueError, OSError) as exc:
        print(f"stack config error: {exc}", file=sys.stderr)
        return 1
    if args.only:
        wanted = {name.strip() for name in args.only.split(",") if name.strip()}
        unknown = wanted - {c.name for c in settings.children}
        if unknown:
            print(f"unknown children: {sorted(unknown)}", file=sys.stderr)
            return 1
        settings = settings.model_copy(update={"children": [c for c in settings.children if c.name in wanted]})
    printer = PrefixedPrinter(color=settings.color)
    handler = PrinterHandler(printer)
    handler.setFormatter(logging.Formatter("%(message)s"))
    logging.basicConfig(level=logging.INFO, handlers=[handler], force=True)
    stack = Stack(settings, printer)

    received: list[int] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        # Only set flags here: logging could deadlock on a lock the interrupted code holds.
        received.append(signum)
        stack.supervisor.request_stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        stack.start()
    except (ServerUnavailable, ChildFailed) as exc:
        if received:
            logger.info("%s received while starting; stopped", signal.Signals(received[0]).name)
            return 0
        logger.error("the stack could not start: %s", exc)
        return 1
    try:
        stack.run()
        if received:
            logger.info("%s received; shutting down", signal.Signals(received[0]).name)
    finally:
        stack.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
