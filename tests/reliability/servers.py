"""Mosquitto and nx-27017 on fixed ports and data folders that a test can stop and start again, and process figures."""

from __future__ import annotations

import contextlib
import getpass
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import paho.mqtt.client as mqtt

from services.stack.servers import LOOPBACK, find_nx, mongo_ping, nx_command

CONFIG = """\
per_listener_settings false
user {user}
allow_anonymous true
persistence true
persistence_location {dir}/
autosave_interval 30
log_dest file {dir}/mosquitto.log
max_packet_size 16777216
max_queued_messages 100000
max_inflight_messages 200
set_tcp_nodelay true
listener {port} 127.0.0.1
"""


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _accepts(port: int) -> bool:
    with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
        return True
    return False


class RestartableBroker:
    """Mosquitto on one port, its sessions and queued messages kept on disk across restarts.

    It runs as the current user (started as root, Mosquitto would switch to ``mosquitto`` and could not write
    its persistence file into the test's folder).
    """

    def __init__(self, workdir: Path) -> None:
        binary = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
        self.port = free_port()
        self.url = f"mqtt://127.0.0.1:{self.port}"
        self.log = workdir / "mosquitto.log"
        self._conf = workdir / "mosquitto.conf"
        self._conf.write_text(CONFIG.format(dir=workdir, port=self.port, user=getpass.getuser()))
        self._command = [binary, "-c", str(self._conf)]
        self.process: subprocess.Popen[bytes] | None = None
        self.restarts = 0

    def start(self, timeout_s: float = 10.0) -> None:
        """Start it and wait until it accepts connections."""
        self.process = subprocess.Popen(self._command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout_s
        while not _accepts(self.port):
            if self.process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"mosquitto did not start on {self.port}: {self.log.read_text()[-2000:]}")
            time.sleep(0.02)

    def stop(self, sig: signal.Signals = signal.SIGTERM, timeout_s: float = 10.0) -> None:
        """Stop it with ``sig`` and wait for the exit."""
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(sig)
            self.process.wait(timeout_s)
        self.process = None

    def restart(self, sig: signal.Signals = signal.SIGTERM, down_s: float = 0.3) -> None:
        """Stop, stay down ``down_s``, start again."""
        self.stop(sig)
        time.sleep(down_s)
        self.start()
        self.restarts += 1


class RestartableNx:
    """nx-27017 (the MongoDB-protocol server on SQLite) on one port and one data folder, across restarts."""

    def __init__(self, workdir: Path) -> None:
        self.port = free_port()
        self.uri = f"mongodb://{LOOPBACK}:{self.port}"
        self.data_dir = workdir / "nx"
        self._command = nx_command(find_nx(), self.port, self.data_dir)
        self.process: subprocess.Popen[bytes] | None = None

    def start(self, timeout_s: float = 20.0) -> None:
        """Start it and wait until it answers ``ping``."""
        self.process = subprocess.Popen(self._command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout_s
        while not mongo_ping(self.uri, 0.2):
            if self.process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"nx-27017 did not start on {self.port} (log: {self.data_dir / 'nx-27017.log'})")
            time.sleep(0.05)

    def stop(self, sig: signal.Signals = signal.SIGTERM, timeout_s: float = 10.0) -> None:
        """Stop it with ``sig`` and wait for the exit; the port is closed when this returns."""
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(sig)
            self.process.wait(timeout_s)
        self.process = None


def rss_bytes(pid: int) -> int:
    """Resident memory of a process (bytes), from /proc."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise ValueError(f"no VmRSS for {pid}")


def acked(info: mqtt.MQTTMessageInfo) -> bool:
    """Whether the broker sent the PUBACK. A message published while disconnected keeps the info's rc
    NO_CONN (so ``is_published`` raises) although paho queues it and sends it after the reconnect."""
    return bool(info._published)
