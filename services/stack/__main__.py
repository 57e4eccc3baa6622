"""``python -m services.stack [--config FILE]``: run the local stack until Ctrl-C or SIGTERM."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from pathlib import Path
from types import FrameType

from pydantic import ValidationError

from services.stack.config import StackSettings, load_settings
from services.stack.logs import PrefixedPrinter, PrinterHandler
from services.stack.servers import ServerUnavailable
from services.stack.stack import Stack
from services.stack.supervisor import ChildFailed
from shared.bus import BusSettings
from shared.settings import current_mode, uri_credentials_problem

logger = logging.getLogger("services.stack")


def production_problems(settings: StackSettings) -> list[str]:
    """What the stack refuses in production: its embedded servers, which have no accounts, and weak credentials."""
    problems: list[str] = []
    if settings.mqtt_url is None:
        problems.append(
            "MQTT_URL: unset, so the stack would start its embedded broker, which lets anyone in without a"
            " password (broker/mosquitto.dev.conf); point it at a broker with accounts"
        )
    if settings.mongo_uri is None:
        problems.append(
            "MONGO_URI: unset, so the stack would start nx-27017, which has no accounts; point it at a MongoDB"
            " with a user and a password"
        )
    else:
        problem = uri_credentials_problem(settings.mongo_uri)
        if problem:
            problems.append(f"MONGO_URI: {problem}")
    if settings.mqtt_url is not None:
        try:  # built unchecked, so that every problem is listed with the others
            bus = BusSettings(url=settings.mqtt_url, mode="development")
        except ValidationError as exc:
            problems.extend(str(error["msg"]) for error in exc.errors())
        else:
            problems.extend(bus.production_problems())
    return problems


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
    try:
        production = current_mode() == "production"
    except ValidationError as exc:
        print(f"stack config error: {exc}", file=sys.stderr)
        return 1
    problems = production_problems(settings) if production else []
    if problems:
        print("production mode (INUS_MODE=production) refuses to start the stack:", file=sys.stderr)
        for problem in problems:
            print(f"    {problem}", file=sys.stderr)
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
