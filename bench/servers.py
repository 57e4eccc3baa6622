"""Throw-away local servers for benchmarks: an anonymous Mosquitto on a free port."""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from services.stack.servers import find_mosquitto, free_port, port_open


def wait_for_port(port: int, timeout: float = 10.0) -> None:
    """Block until something accepts connections on ``port``."""
    deadline = time.monotonic() + timeout
    while not port_open("127.0.0.1", port):
        if time.monotonic() > deadline:
            raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout}s")
        time.sleep(0.05)


@contextlib.contextmanager
def local_mosquitto() -> Iterator[int]:
    """Run an anonymous Mosquitto on a free loopback port; yields the port."""
    binary = find_mosquitto()
    if binary is None:
        raise RuntimeError("mosquitto is not installed (apt-get install mosquitto)")
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        conf = Path(tmp) / "mosquitto.conf"
        settings = ["allow_anonymous true", "max_queued_messages 100000", "set_tcp_nodelay true"]
        conf.write_text("\n".join([f"listener {port} 127.0.0.1", *settings]) + "\n")
        proc = subprocess.Popen([binary, "-c", str(conf)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            wait_for_port(port)
            yield port
        finally:
            proc.terminate()
            proc.wait(5)
