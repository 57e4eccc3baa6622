"""Throw-away local servers for benchmarks: Mosquitto on a free port, and nx-27017 (or ``MONGO_URI``)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from broker.conf import DEVELOPMENT_CONF, render
from services.stack.servers import LOOPBACK, find_mosquitto, find_nx, free_port, mongo_ping, nx_command, port_open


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


@contextlib.contextmanager
def process(command: list[str], ready: Callable[[], bool], workdir: Path, name: str) -> Iterator[None]:
    """A child server, waited for until ``ready()``, stopped afterwards (its output in ``workdir/name.log``)."""
    log = (workdir / f"{name}.log").open("wb")
    child = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while not ready():
            if child.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{name} did not start; see {workdir / (name + '.log')}")
            time.sleep(0.1)
        yield
    finally:
        child.terminate()
        try:
            child.wait(10)
        except subprocess.TimeoutExpired:
            child.kill()
        log.close()


@contextlib.contextmanager
def dev_mosquitto(workdir: Path, *, unlimited_queue: bool = False) -> Iterator[str]:
    """Mosquitto with broker/'s development config (anonymous), its queue limit lifted if asked; yields its URL."""
    binary = find_mosquitto()
    if binary is None:
        raise SystemExit("mosquitto is not installed (apt-get install mosquitto)")
    mqtt_port = free_port()
    conf = workdir / "mosquitto.conf"
    values = {"max_queued_messages": "0"} if unlimited_queue else {}
    text = render(DEVELOPMENT_CONF.read_text(), ports={1883: mqtt_port}, host=LOOPBACK, values=values)
    conf.write_text(text)
    with process([binary, "-c", str(conf)], lambda: port_open(LOOPBACK, mqtt_port), workdir, "mosquitto"):
        yield f"mqtt://{LOOPBACK}:{mqtt_port}"


@contextlib.contextmanager
def servers(workdir: Path, *, unlimited_queue: bool = True) -> Iterator[tuple[str, str, str]]:
    """(mqtt url, mongo uri, database server name): :func:`dev_mosquitto`, and nx-27017 unless ``MONGO_URI``
    is set."""
    with dev_mosquitto(workdir, unlimited_queue=unlimited_queue) as mqtt_url:
        external = os.environ.get("MONGO_URI")
        if external:
            yield mqtt_url, external, "mongodb (MONGO_URI)"
            return
        mongo_port = free_port()
        uri = f"mongodb://{LOOPBACK}:{mongo_port}"
        command = nx_command(find_nx(), mongo_port, workdir / "nx")
        with process(command, lambda: mongo_ping(uri), workdir, "nx-27017"):
            yield mqtt_url, uri, "nx-27017"
