"""Embedded fallback broker: run amqtt (MQTT 3.1.1 only) anonymously on one loopback port.

``python -m services.stack.amqtt_broker --port N``. The local stack starts it only when no ``mosquitto``
binary is installed; MQTT v5 clients (the platform's bus) are refused by amqtt, so this broker is a
last resort for MQTT 3.1.1 tools, and the stack says so when it starts it.
"""

from __future__ import annotations

import argparse
import asyncio
import importlib.util
import logging
import signal
import sys

logger = logging.getLogger(__name__)


async def serve(host: str, port: int) -> None:
    """Serve until SIGTERM or SIGINT."""
    from amqtt.broker import Broker

    config = {
        "listeners": {"default": {"type": "tcp", "bind": f"{host}:{port}"}},
        "plugins": {"amqtt.plugins.authentication.AnonymousAuthPlugin": {"allow_anonymous": True}},
    }
    broker = Broker(config)
    await broker.start()
    logger.info("amqtt listening on %s:%d (MQTT 3.1.1 only)", host, port)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)
    await stop.wait()
    await broker.shutdown()


def main(argv: list[str] | None = None) -> int:
    """Command line: ``--host`` and ``--port``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("transitions").setLevel(logging.WARNING)
    if importlib.util.find_spec("amqtt") is None:
        print("amqtt is not installed: pip install amqtt (or install mosquitto)", file=sys.stderr)
        return 2
    asyncio.run(serve(args.host, args.port))
    return 0


if __name__ == "__main__":
    sys.exit(main())
